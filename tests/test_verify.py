"""igcbsph verify: its reference data, analytic solutions, case files, report and exit code.
The cases themselves run at the quick level in test_verify_cases.py."""

import math
import tomllib
from importlib import resources
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import igcbsph

from igcbsph import config, example
from igcbsph.config.case import dumps
from igcbsph.verify import Check, Outcome, report
from igcbsph.verify import reference as ref
from igcbsph.verify.cases import CASES, _draft_ratio
from igcbsph.verify.runner import case_file

REFERENCE_FILES = sorted(p.name for p in (resources.files("igcbsph.verify") / "reference").iterdir() if p.name.endswith(".csv"))


@pytest.mark.parametrize("name", REFERENCE_FILES)
def test_every_reference_file_names_its_source_and_units(name):
    t = ref.table(name)
    assert len(t.source) > 40 and ("(19" in t.source or "(20" in t.source), f"{name}: the source line names no year"
    assert t.units
    assert all(len(v) >= 6 and np.all(np.isfinite(v)) for v in t.columns.values())


def test_ghia_tables_hold_the_published_extremes():
    """Re = 100: the u minimum -0.21090 at y = 0.4531, the v extremes 0.17527 at x = 0.2344 and
    -0.24533 at x = 0.8047, and the no-slip ends (Ghia et al. 1982, Tables I and II)."""
    u, v = ref.table("ghia1982_re100_u.csv"), ref.table("ghia1982_re100_v.csv")
    assert u["u"].min() == -0.21090 and u["y"][np.argmin(u["u"])] == 0.4531
    assert v["v"].max() == 0.17527 and v["x"][np.argmax(v["v"])] == 0.2344
    assert v["v"].min() == -0.24533 and v["x"][np.argmin(v["v"])] == 0.8047
    assert u["u"][u["y"] == 1.0] == 1.0 and u["u"][u["y"] == 0.0] == 0.0


def test_buchner_p1_reads_as_the_published_figure():
    """Buchner (2002), P1: dry until T = 2.4, a rise to 0.69 by 2.8, a plateau near 0.54 over
    3.5 <= T <= 5 and the second wave's peak near 5.8."""
    d = ref.table("buchner2002_p1.csv")
    T, P = d["T"], d["P"]
    assert np.abs(P[T < 2.43]).max() < 0.03
    assert 0.65 < P[(T > 2.6) & (T < 3.0)].max() < 0.72
    assert 0.52 < P[(T >= 3.5) & (T <= 5.0)].mean() < 0.56
    assert 5.7 < T[np.argmax(P)] < 5.9


def test_archimedes_draft_of_a_disk():
    """Half the density floats half under (d = R); a segment of depth d holds 0.8 of the area
    at the paper's 800 kg/m^3 (d = 1.4919 R, the circular-segment area checked directly)."""
    assert ref.floating_draft(1.0, 0.5) == pytest.approx(1.0, abs=1e-12)
    d = ref.floating_draft(0.05, 0.8)
    theta = 2 * math.acos(1 - d / 0.05)
    assert 0.5 * 0.05**2 * (theta - math.sin(theta)) == pytest.approx(0.8 * math.pi * 0.05**2, rel=1e-12)
    assert d / 0.05 == pytest.approx(1.4919, abs=1e-4)


def _area_below(corners, level):
    """Area of a convex polygon below y = level: the polygon clipped by the half-plane, shoelace."""
    kept = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0)):
        if a[1] <= level:
            kept.append(a)
        if (a[1] - level) * (b[1] - level) < 0:
            kept.append(a + (level - a[1]) / (b[1] - a[1]) * (b - a))
    x, y = np.array(kept).T
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


@pytest.mark.parametrize("theta", [0.0, 0.05, -0.14, 0.2])
def test_a_tilted_boxs_draft_ratio_is_its_area_under_water_over_archimedes(theta):
    """The three-body case reads a floating box's draft along its own axis: times its width it is
    the area under a horizontal water line while the line crosses both sides, whatever the
    angle. Against the rectangle's corners clipped by the water line, to round-off."""
    w, h, rho_b, rho_w = 0.16, 0.08, 800.0, 1000.0
    spec = SimpleNamespace(density=rho_b, mesh=SimpleNamespace(type="box", size=(w, h)))
    c, s = math.cos(theta), math.sin(theta)
    for y in (-0.02, -0.012, 0.0):
        corners = np.array([[c * px - s * py, s * px + c * py + y] for px, py in
                            [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]])
        exact = _area_below(corners, 0.0) / (rho_b / rho_w * w * h)
        assert _draft_ratio(spec, np.array([0.0]), np.array([y]), np.array([theta]), rho_w) == pytest.approx(exact, rel=1e-12)


def test_standing_wave_frequency_and_its_limits():
    """omega^2 = g k tanh(k H): the example's first mode (L = 1 m, H = 0.5 m) at 5.314 rad/s
    (period 1.182 s); deep water sqrt(g k), shallow water k sqrt(g H)."""
    assert ref.standing_wave_frequency(9.8, math.pi, 0.5) == pytest.approx(5.314, abs=5e-4)
    assert ref.standing_wave_frequency(9.8, math.pi, 50.0) == pytest.approx(math.sqrt(9.8 * math.pi), rel=1e-12)
    assert ref.standing_wave_frequency(9.8, 1e-3, 0.5) == pytest.approx(1e-3 * math.sqrt(9.8 * 0.5), rel=1e-6)


def test_channel_series_start_at_rest_and_reach_the_steady_profiles():
    y = np.linspace(0.0, 1.0, 11)
    assert np.abs(ref.couette(y[1:-1], 1e-6, 1.0, 1.0, 0.1)).max() < 0.01
    assert np.abs(ref.poiseuille(y, 1e-6, 1.0, 1.0, 0.1)).max() < 1e-4
    np.testing.assert_allclose(ref.couette(y, 50.0, 1.0, 1.0, 0.1), y, atol=1e-12)
    np.testing.assert_allclose(ref.poiseuille(y, 50.0, 1.0, 1.0, 0.1), 5.0 * y * (1 - y), atol=1e-12)


def test_elliptical_drop_keeps_its_area_and_stretches_along_y():
    a, b = ref.elliptical_drop(0.0076)
    assert a * b == pytest.approx(1.0, rel=1e-6)
    assert 1.9 < b < 2.0 and a < 0.55


def test_observed_order_of_a_power_law():
    s = np.array([0.04, 0.02, 0.01])
    assert ref.observed_order(s, 3.0 * s**1.5) == pytest.approx(1.5, abs=1e-12)


@pytest.mark.parametrize("name", sorted(p.name for p in example("cylinder_drop.toml").parent.glob("*.toml")))
def test_every_example_round_trips_through_the_case_writer(name):
    table = tomllib.loads(example(name).read_text())
    assert tomllib.loads(dumps(table)) == table


def test_a_written_case_file_is_the_case_with_its_overrides(tmp_path):
    path = case_file(tmp_path / "c.toml", "cylinder_drop.toml", {"fluid.spacing": 0.02, "wall.0.integration_points": 4})
    assert path.read_text().startswith("# examples/cylinder_drop.toml with --set fluid.spacing=0.02")
    cfg = config.load(path)
    assert cfg.fluid.spacing == 0.02 and cfg.wall[0].integration_points == 4
    assert cfg == config.load(example("cylinder_drop.toml"), {"fluid.spacing": 0.02, "wall.0.integration_points": 4})


def test_a_check_passes_at_its_level_bound_and_never_on_nan():
    assert Check("e", 0.03, 0.02, 0.04, level="quick").passed
    assert not Check("e", 0.03, 0.02, 0.04, level="full").passed
    assert not Check("e", float("nan"), 0.02, 0.04).passed
    o = Outcome("x", "X", "ref", "full", checks=[Check("e", 0.01, 0.02, 0.04)])
    assert o.passed and not Outcome("x", "X", "ref", "full").passed  # a case without a check does not pass
    o.error = "step 3: non-finite p"
    assert not o.passed


def test_a_known_failure_is_expected_only_in_its_named_checks(tmp_path):
    """A known failure that fails in another check than it names is a plain failure, in the
    report as on the command line."""
    named = Check("fastest, 4 points", 0.09, 0.01, 0.01)
    other = Check("mean pressure error", 0.05, 0.02, 0.02)
    fine = Check("wall force", 0.001, 0.01, 0.01)
    as_named = Outcome("hydrostatic", "H", "ref", "full", checks=[named, fine], known_failure="slides",
                       failing=["fastest"])
    assert as_named.failed_as_expected and as_named.expected_failures == [named] and not as_named.unexpected_failures
    beyond = Outcome("hydrostatic", "H", "ref", "full", checks=[named, other], known_failure="slides", failing=["fastest"])
    assert not beyond.failed_as_expected and beyond.unexpected_failures == [other]
    unnamed = Outcome("three_bodies", "T", "ref", "full", checks=[named, other], known_failure="heave")
    assert unnamed.failed_as_expected  # no checks named: any may fail
    passing = Outcome("hydrostatic", "H", "ref", "full", checks=[fine], known_failure="slides", failing=["fastest"])
    assert passing.passed and not passing.failed_as_expected
    unfinished = Outcome("hydrostatic", "H", "ref", "full", checks=[named], known_failure="slides", error="step 3")
    assert not unfinished.failed_as_expected
    beyond.name = "neutral_buoyancy"  # the report links each case by name
    text = report.write(tmp_path, [as_named, beyond], "full", 1.0, 1).read_text()
    rows = [ln for ln in text.splitlines() if ln.startswith("| [")]  # the summary's
    assert rows[0].endswith("| **FAIL** (expected) | 0 s |") and rows[1].endswith("| **FAIL** | 0 s |")


def test_the_report_escapes_table_pipes_and_marks_failures(tmp_path):
    ok = Outcome("couette", "Couette", "series", "quick", checks=[Check("|u - u_exact|", 0.001, 0.02, 0.02, "%", "quick")])
    bad = Outcome("neutral_buoyancy", "Neutral", "stays", "quick", checks=[Check("moved", 0.2, 0.1, 0.1, level="quick")],
                  known_failure="sinks 0.26 l0")
    text = report.write(tmp_path, [ok, bad], "quick", 1.0, 1).read_text()
    assert "\\|u - u_exact\\|" in text and "0.1 %" in text
    assert "**FAIL** (expected)" in text and "1 of 2 cases pass" in text


def test_the_command_lists_the_cases_and_refuses_an_unknown_one(tmp_path):
    r = igcbsph("verify", "--list", cwd=tmp_path)
    assert r.returncode == 0 and all(name in r.stdout for name in CASES)
    r = igcbsph("verify", "--only", "no_such_case", "--out", tmp_path / "v", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no_such_case" in r.stderr and "Traceback" not in r.stderr


def test_one_quick_case_through_the_command(tmp_path):
    """The cheapest case end to end: its line, exit 0, the report, figure and rerunnable case."""
    r = igcbsph("verify", "--quick", "--only", "couette", "--out", tmp_path / "v", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert any(line.startswith("couette") and "pass" in line for line in r.stdout.splitlines())
    text = (tmp_path / "v" / "REPORT.md").read_text()
    assert "(cases/couette-1.toml)" in text and "figures/couette-profiles.png" in text
    assert (tmp_path / "v" / "figures" / "couette-profiles.png").stat().st_size > 10_000
    assert igcbsph("check", tmp_path / "v" / "cases" / "couette-1.toml", cwd=tmp_path).returncode == 0


def test_the_exit_code_is_0_only_when_every_case_passes(tmp_path, monkeypatch, capsys):
    """Two stand-in cases, one within its bound and one past it: the command exits 0 on the
    first alone, 1 with both, and a failing case's line says FAIL."""
    from igcbsph import cli
    from igcbsph.verify import cases

    monkeypatch.setitem(cases.CASES, "within", cases.Spec("within", "-", lambda ctx: ctx.check("e", 0.5, 1.0, 1.0)))
    monkeypatch.setitem(cases.CASES, "past", cases.Spec("past", "-", lambda ctx: ctx.check("e", 2.0, 1.0, 1.0)))
    assert cli.main(["verify", "--quick", "--only", "within", "--out", str(tmp_path / "a")]) == 0
    assert cli.main(["verify", "--quick", "--only", "within", "past", "--out", str(tmp_path / "b")]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert any(line.startswith("past") and "FAIL" in line for line in lines)
    assert "1 of 2 cases pass" in lines[-1]


def test_a_report_rebuilt_from_the_saved_outcomes_matches_the_first(tmp_path):
    """--report: the outcomes saved in results/*.json give the same report below its header."""
    from igcbsph.verify import Convergence, rebuild, save_outcome
    from igcbsph.verify.runner import Run

    run = Run("L/16", tmp_path / "cases" / "couette-1.toml", tmp_path / "runs" / "couette-1", 0.0625, 320, 1600, 11.9)
    o = Outcome("couette", "Couette", "series", "full", checks=[Check("|u - u_exact|", 0.003, 0.02, 0.02, "%")], runs=[run],
                convergence=[Convergence("error", [0.1, 0.05, 0.025], [0.04, 0.01, 0.0025], 2.0)], wall_time=12.0)
    save_outcome(o, tmp_path)
    first = report.write(tmp_path, [o], "full", 12.0, 1).read_text()
    rebuild(tmp_path)
    again = (tmp_path / "REPORT.md").read_text()
    cut = first.index("## Summary")
    assert again[again.index("## Summary"):] == first[cut:]
    assert "(cases/couette-1.toml)" in again and "observed order 2.00" in again
    assert "not in this report" in again and "cylinder_drop" in again  # the cases it lacks are named
