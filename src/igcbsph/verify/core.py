"""What a verification case records: checks (a value against the bound of its level), the runs it
made, convergence studies, figures and notes (Outcome), and what it works with (Context)."""

import math
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib.pyplot as plt

from ..config.case import load
from .reference import observed_order
from .runner import example_path, simulate


@dataclass
class Check:
    what: str  # the measure, in words
    value: float  # measured, >= 0: an error, a distance, a count
    full: float  # the bound at full resolution
    quick: float  # the bound at --quick resolution (None: checked at full resolution only)
    unit: str = ""  # "%" multiplies value and bounds by 100 in the report
    level: str = "full"

    @property
    def bound(self):
        return self.full if self.level == "full" else self.quick

    @property
    def passed(self):
        return math.isfinite(self.value) and self.value <= self.bound


@dataclass
class Convergence:
    measure: str
    spacings: list  # l0 [m], coarse to fine
    errors: list
    order: float  # least-squares slope of log(error) against log(l0)


@dataclass
class Outcome:
    name: str
    title: str
    reference: str
    level: str
    checks: list = field(default_factory=list)
    runs: list = field(default_factory=list)
    figures: list = field(default_factory=list)  # file names in the report's figures/ folder
    convergence: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    error: str = ""  # why the case did not finish
    known_failure: str = ""  # why a failing case is expected to fail on the current defaults
    failing: list = field(default_factory=list)  # of a known failure: the starts of its failing checks' labels (empty: any)
    wall_time: float = 0.0

    @property
    def passed(self):
        return not self.error and bool(self.checks) and all(c.passed for c in self.checks)

    @property
    def expected_failures(self):
        """The checks that fail as the known failure says they do."""
        if not self.known_failure:
            return []
        return [c for c in self.checks if not c.passed and (not self.failing or c.what.startswith(tuple(self.failing)))]

    @property
    def unexpected_failures(self):
        """The checks that fail where no known failure says they would."""
        expected = self.expected_failures
        return [c for c in self.checks if not c.passed and c not in expected]

    @property
    def failed_as_expected(self):
        """Finished, failing in the known failure's checks and in no other."""
        return not self.error and bool(self.expected_failures) and not self.unexpected_failures


class Context:
    """What a case function works with: its level, its folders and the recorders."""

    def __init__(self, outcome: Outcome, work: Path):
        self.outcome = outcome
        self.quick = outcome.level == "quick"
        self.work = Path(work)

    def pick(self, full, quick):
        return quick if self.quick else full

    def case(self, example, overrides):
        """The case a run of example with overrides will have, without running it."""
        return load(example_path(example), overrides)

    def simulate(self, label, example, overrides, each_step=None, step=None):
        """Run a packaged example with overrides (runner.simulate); return (case, model) as the
        run left them."""
        key = f"{self.outcome.name}-{len(self.outcome.runs) + 1}"
        run, case, model = simulate(self.work, key, label, example, overrides, each_step, step)
        self.outcome.runs.append(run)
        return case, model

    def check(self, what, value, full, quick, unit=""):
        self.outcome.checks.append(Check(what, float(value), full, quick, unit, self.outcome.level))

    def converge(self, measure, spacings, errors):
        self.outcome.convergence.append(
            Convergence(measure, [float(s) for s in spacings], [float(e) for e in errors], observed_order(spacings, errors)))

    def note(self, text):
        self.outcome.notes.append(text)

    def save(self, fig, stem):
        folder = self.work / "figures"
        folder.mkdir(parents=True, exist_ok=True)
        name = f"{self.outcome.name}-{stem}.png"
        fig.savefig(folder / name, dpi=120)
        plt.close(fig)
        self.outcome.figures.append(name)
