"""Every verification case at the quick level (`igcbsph verify --quick`), one test each: its
checks against their bounds (the validation's tolerances, docs/verification/REPORT.md), and,
where the quick level measures far inside a bound, a regression bound near the figure measured
here, so that a change which loses accuracy fails before it reaches the published tolerance.

A case marked as a known failure must still fail, in the checks it names and no others (strict:
one that starts passing must be unmarked, in verify/cases.py), and is then reported as xfail.
"""

import pytest

from igcbsph.verify import CASES, run_case

QUICK = [name for name, spec in CASES.items() if spec.quick]
FAST = {"dam_break", "elliptical_drop", "dry_friction"}  # under 10 s each at the quick level; the rest are slow
# the slow ones' seconds at the quick level, measured in the suite on 2 cores: the longest start first (conftest)
SECONDS = {"sinking_disk": 270, "hydrostatic": 195, "standing_wave": 155, "dam_break_impact": 85, "cavity": 80,
           "cylinder_drop": 70, "neutral_buoyancy": 50, "dry_bounce": 42, "momentum": 38}

# case -> {start of a check's label: regression bound}, each with the quick level's measured
# figure and the margin (bound over figure)
REGRESSION = {
    "hydrostatic": {
        "mean pressure error / (rho g H), 1 point(s), nu = 0.001": 1e-3,  # 0.042 % (margin 2.4)
        "near-wall pressure error / (rho g H), 1 point(s), nu = 0.001": 1e-3,  # 0.038 % (2.6)
        "mean pressure error / (rho g H), 4 point(s), nu = 0.001": 3e-3,  # 0.115 % (2.6)
        "near-wall pressure error / (rho g H), 4 point(s), nu = 0.001": 3e-3,  # 0.103 % (2.9)
        "|wall force / weight - 1|, 1 point(s), nu = 0.001": 5e-6,  # 1.7e-6 (2.9)
        "|wall force / weight - 1|, 4 point(s), nu = 0.001": 3e-4,  # 1.15e-4 (2.6)
        "fastest particle from 1 s / sqrt(g H), 1 point(s), nu = 0.001": 1e-3,  # 3.8e-4 (2.6)
    },
    "couette": {
        "largest |u - u_exact| / u_max": 7.5e-3,  # 0.30, 0.16, 0.12 % at the three times (2.5)
        "largest |u - u_steady| / u_max": 2e-3,  # 0.081 % (2.5)
    },
    "standing_wave": {"|omega / linear theory - 1|": 0.0125},  # 0.49 % (2.5)
    "dam_break": {"largest front error after the shift": 0.04},  # 2.0 % (2.0; the measurement's scatter)
    "dam_break_impact": {"|plateau / measured - 1|": 0.08},  # 3.7 % (2.2)
    "elliptical_drop": {"|top / b - 1|": 0.015, "|bottom / b - 1|": 0.015},  # 0.55 % (2.7)
    "submerged_cylinder": {"|mean fx|": 1e-9},  # 1e-11, round-off in a mirror-symmetric case
    "neutral_buoyancy": {"largest rotation [deg]": 1e-6},  # 1.4e-8 deg, round-off (as above)
    "momentum": {"largest relative momentum residual": 1e-13},  # 6.9e-16 and 2.6e-15 (38)
    "sinking_disk": {"|mean floor force": 5e-3},  # 0.17 % (2.9)
    "dry_bounce": {
        "|first rebound / (e^2 h0) - 1|, e = 0.5": 2.5e-3,  # 0.090 % (2.8)
        "|first rebound / (e^2 h0) - 1|, e = 0.9": 0.025,  # 0.95 % (2.6)
        "largest |floor force / m g - 1| at rest, e = 0.5": 1e-9,  # 3.6e-12
        "largest |floor force / m g - 1| at rest, e = 0.9": 2e-5,  # 7.4e-6 (2.7)
    },
    "dry_friction": {"|": 2.5e-3},  # 0.064, 0.061 and 0.093 % (2.7)
    "dry_stack": {"largest |": 1e-6, "largest movement": 1e-9},  # 1.5e-7, 2.1e-7 (4.8); 3.5e-10 m (2.9)
}


def shown(c):
    return f"{c.what}: {c.value:.4g} against {c.bound:.4g}"


@pytest.mark.parametrize("name", [n if n in FAST else pytest.param(n, marks=pytest.mark.slow(seconds=SECONDS.get(n, 30)))
                                  for n in QUICK])
def test_quick_case_meets_its_reference(name, tmp_path):
    spec = CASES[name]
    outcome = run_case(name, "quick", tmp_path)
    assert not outcome.error, f"{name} did not finish: {outcome.error}"
    assert outcome.checks, f"{name} made no check"
    expected = outcome.expected_failures
    unexpected = [shown(c) for c in outcome.unexpected_failures]
    assert not unexpected, f"{name}: " + "; ".join(unexpected)
    if spec.known_failure:
        assert expected, f"{name} now passes: unmark its known failure ({spec.known_failure})"
    for start, bound in REGRESSION.get(name, {}).items():
        matched = [c for c in outcome.checks if c.what.startswith(start)]
        assert matched, f"{name}: no check starts with {start!r}"
        for c in matched:
            assert c.value <= bound, f"{name}: {c.what} = {c.value:.4g}, over its regression bound {bound:.4g}"
    if expected:
        pytest.xfail(f"{spec.known_failure}; failing: {'; '.join(shown(c) for c in expected)}")


def test_the_regression_bounds_name_quick_cases():
    assert set(REGRESSION) <= set(QUICK) and FAST <= set(QUICK)
