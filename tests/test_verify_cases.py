"""Every verification case at the quick level (`igcbsph verify --quick`), one test each: its
checks against their bounds (the validation's tolerances, docs/verification/REPORT.md), and,
where the quick level measures far inside a bound, a regression bound near the figure measured
here, so that a change which loses accuracy fails before it reaches the published tolerance.

A case marked as a known failure must still fail, in the checks it names and no others (strict:
one that starts passing must be unmarked, in verify/cases.py), and is then reported as xfail. Each case is a class of its own, so that pytest-xdist
(--dist loadscope) spreads the cases over the workers.
"""

import pytest

from igcbsph.verify import CASES, run_case

QUICK = [name for name, spec in CASES.items() if spec.quick]

# case -> {start of a check's label: regression bound}, each with the quick level's measured
# figure and the margin (bound over figure)
REGRESSION = {
}


def shown(c):
    return f"{c.what}: {c.value:.4g} against {c.bound:.4g}"


class VerificationCase:
    name = ""

    def test_meets_its_reference(self, tmp_path):
        spec = CASES[self.name]
        outcome = run_case(self.name, "quick", tmp_path)
        assert not outcome.error, f"{self.name} did not finish: {outcome.error}"
        assert outcome.checks, f"{self.name} made no check"
        failing = [c for c in outcome.checks if not c.passed]
        expected = [c for c in failing if spec.known_failure and (not spec.failing or c.what.startswith(spec.failing))]
        unexpected = [shown(c) for c in failing if c not in expected]
        assert not unexpected, f"{self.name}: " + "; ".join(unexpected)
        if spec.known_failure:
            assert expected, f"{self.name} now passes: unmark its known failure ({spec.known_failure})"
        for start, bound in REGRESSION.get(self.name, {}).items():
            matched = [c for c in outcome.checks if c.what.startswith(start)]
            assert matched, f"{self.name}: no check starts with {start!r}"
            for c in matched:
                assert c.value <= bound, f"{self.name}: {c.what} = {c.value:.4g}, over its regression bound {bound:.4g}"
        if expected:
            pytest.xfail(f"{spec.known_failure}; failing: {'; '.join(shown(c) for c in expected)}")


for _name in QUICK:
    _test = f"TestQuick_{_name}"
    globals()[_test] = pytest.mark.slow(type(_test, (VerificationCase,), {"name": _name}))


def test_every_quick_case_has_its_test():
    assert {c.name for k, c in globals().items() if k.startswith("TestQuick_")} == set(QUICK)
    assert set(REGRESSION) <= set(QUICK)
