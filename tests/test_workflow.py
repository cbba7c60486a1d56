"""Long runs: checkpoints and --resume (bit for bit), the wall-clock limit, stop signals, the
blow-up guard, progress lines and the log file; the command line as a subprocess where a
user would meet it that way, in process elsewhere."""

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from igcbsph.run import checkpoint
from igcbsph import cli
from igcbsph import config
from igcbsph.errors import CaseError
from igcbsph.run.progress import Progress
from igcbsph.run.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "src" / "igcbsph" / "examples" / "cylinder_drop.toml"
# the paper's case at l0 = 0.02 (1,000 particles, a body and a wall): every table is written
SETS = ["fluid.spacing=0.02", "fluid.relaxation_steps=20", "output.every=0.0075", "output.checkpoint=20"]
TABLES = ("bodies.csv", "walls.csv", "probes.csv")
PROBES = ["probe=[{name = 'floor', position = [0.4, 0.01]}, {name = 'gauge', type = 'gauge', start = [0.6, 0.3], end = [0.6, 0.7]}]"]


@pytest.fixture(autouse=True)
def one_numba_thread(monkeypatch):
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")


def run(out, *extra, end):
    args = ["run", str(CASE), "--out", str(out), "--quiet"]
    for s in [*SETS, f"time.end={end}", *extra]:
        args += ["--set", s]
    return cli.main(args)


def resume(out, *extra, end):
    args = ["run", str(CASE), "--resume", str(out), "--quiet"]
    for s in [*SETS, f"time.end={end}", *extra]:
        args += ["--set", s]
    return cli.main(args)


def final_state(out):
    with np.load(out / checkpoint.NAME) as f:
        # every part's rigid state (the body's among them: one state per body)
        return {k: f[k] for k in f.files if k in ("step", "x", "u", "p", "m") or k.startswith("part")}


def assert_same_run(a, b):
    for name in TABLES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    sa, sb = final_state(a), final_state(b)
    for k in sa:
        assert np.array_equal(sa[k], sb[k]), k


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """The reference: 60 steps in one go."""
    out = tmp_path_factory.mktemp("straight")
    os.environ["NUMBA_NUM_THREADS"] = "1"
    assert run(out, *PROBES, end=0.03) == 0
    return out


def test_resumed_run_is_identical_to_a_straight_one(straight, tmp_path):
    """30 steps (the last checkpoint at the end, between the every-20 ones), then 30 more."""
    out = tmp_path / "two"
    assert run(out, *PROBES, end=0.015) == 0
    assert final_state(out)["step"] == 30
    assert resume(out, *PROBES, end=0.03) == 0
    assert_same_run(straight, out)
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "completed" and meta["steps"] == 60
    steps = np.loadtxt(out / "bodies.csv", delimiter=",", skiprows=1, usecols=0)
    assert np.array_equal(steps, np.arange(1, 61))  # no row lost or doubled at the join


def test_wall_clock_limit_checkpoints_and_resume_finishes_identically(straight, tmp_path):
    out = tmp_path / "limited"
    args = ["run", str(CASE), "--out", str(out), "--quiet", "--max-wall-time", "1e-9"]
    for s in [*SETS, *PROBES, "time.end=0.03"]:
        args += ["--set", s]
    assert cli.main(args) == 0
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "stopped" and meta["steps"] == 1
    assert final_state(out)["step"] == 1
    assert resume(out, *PROBES, end=0.03) == 0
    assert_same_run(straight, out)


def subprocess_run(out, *extra):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), NUMBA_NUM_THREADS="1")
    args = [sys.executable, "-m", "igcbsph.cli", "run", str(CASE), "--out", str(out)]
    for s in [*SETS, *PROBES, *extra]:
        args += ["--set", s]
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_step(out, step, proc, timeout=120.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if (out / checkpoint.NAME).exists():
            try:
                if final_state(out)["step"] >= step:
                    return
            except (OSError, ValueError, KeyError):
                pass
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError("no checkpoint in time")


def test_killed_run_resumes_identically(straight, tmp_path):
    """SIGKILL part way (tables may hold rows beyond the checkpoint, a snapshot may be half
    written): the resumed run cuts them and ends as the straight one did."""
    out = tmp_path / "killed"
    proc = subprocess_run(out, "time.end=0.03", "output.checkpoint=5")
    wait_for_step(out, 20, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL  # killed, not finished
    assert 20 <= checkpoint.read(out / checkpoint.NAME)["step"] < 60  # the last checkpoint is whole
    assert resume(out, *PROBES, "output.checkpoint=5", end=0.03) == 0
    for name in TABLES:
        assert (straight / name).read_bytes() == (out / name).read_bytes(), name
    a, b = final_state(straight), final_state(out)
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_sigterm_checkpoints_after_the_step_and_exits_143(tmp_path):
    out = tmp_path / "term"
    proc = subprocess_run(out, "time.end=5")
    wait_for_step(out, 20, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "interrupted"
    assert final_state(out)["step"] == meta["steps"]  # a checkpoint at the step it stopped
    assert "--resume" in err.strip().splitlines()[-1] and "Traceback" not in err


def test_checkpoint_write_that_dies_leaves_the_last_one_whole(tmp_path, monkeypatch):
    """A crash while writing a checkpoint (here: savez raising half way) leaves the previous
    checkpoint readable and unchanged."""
    cfg = config.load(CASE, [*SETS, "time.end=0.01"])
    sim = Simulation(cfg, tmp_path, quiet=True)
    sim.run()
    before = (tmp_path / checkpoint.NAME).read_bytes()

    def broken(fh, **arrays):
        fh.write(b"PK\x03\x04 half a file")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    with pytest.raises(OSError):
        checkpoint.save(tmp_path / checkpoint.NAME, sim.model.state(), {}, {})
    assert (tmp_path / checkpoint.NAME).read_bytes() == before
    assert int(checkpoint.read(tmp_path / checkpoint.NAME)["step"]) == 20


def test_resume_refuses_a_changed_case_and_a_missing_checkpoint(tmp_path):
    out = tmp_path / "a"
    assert run(out, end=0.005) == 0
    cfg = config.load(CASE, [*SETS, "time.end=0.01", "fluid.viscosity=2e-3"])
    with pytest.raises(CaseError, match="fluid.viscosity"):
        Simulation(cfg, out, quiet=True, resume=True)
    cfg = config.load(CASE, [*SETS, "time.end=0.01"])
    with pytest.raises(CaseError, match="no such output folder"):
        Simulation(cfg, tmp_path / "missing", quiet=True, resume=True)
    (tmp_path / "empty").mkdir()
    with pytest.raises(CaseError, match="no checkpoint"):
        Simulation(cfg, tmp_path / "empty", quiet=True, resume=True)


def test_guard_stops_at_a_case_set_speed_and_keeps_the_last_checkpoint(tmp_path, capsys):
    out = tmp_path / "fast"
    code = run(out, "guard.max_speed=0.05", "output.checkpoint=5", end=0.05)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1
    assert "faster than guard.max_speed = 0.05 m/s" in err[0] and err[0].startswith("igcbsph: run failed: step ")
    failed = int(err[0].split("step ")[1].split()[0])
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "failed" and meta["steps"] == failed - 1
    assert final_state(out)["step"] == 5 * ((failed - 1) // 5)  # the last good checkpoint
    rows = np.loadtxt(out / "bodies.csv", delimiter=",", skiprows=1, usecols=0, ndmin=1)
    assert rows.max() == failed - 1  # the tables hold every good step


def test_guard_stops_a_poisson_solve_that_does_not_converge(tmp_path, capsys):
    out = tmp_path / "stiff"
    code = run(out, "poisson.preconditioner=none", "poisson.max_iterations=1", "poisson.tolerance=1e-14", end=0.01)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and "did not converge" in err[0] and "step 1 " in err[0]
    assert checkpoint.read(out / checkpoint.NAME)["step"] == 0


def test_progress_plain_lines_off_a_terminal_and_one_line_on_it():
    plain = io.StringIO()
    p = Progress(plain, 10, 0, plain_every=0.0)
    for k in range(1, 11):
        p.update(k, k * 0.1, 3)
    p.close()
    lines = plain.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in plain.getvalue()
    assert lines[-1].startswith("step 10/10  t = 1 s") and lines[-1].endswith("poisson 3 it") and "left 0:00" in lines[-1]

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    tty = Terminal()
    p = Progress(tty, 10, 0, tty_every=0.0)
    for k in range(1, 11):
        p.update(k, k * 0.1, 3)
    p.close()
    assert tty.getvalue().count("\r") == 10 and tty.getvalue().count("\n") == 1

    quiet = io.StringIO()
    p = Progress(quiet, 10, 0, quiet=True)
    p.update(10, 1.0, 3)
    p.close()
    assert quiet.getvalue() == ""


def test_log_file_holds_the_resolved_case_warnings_and_the_end(tmp_path, capsys):
    out = tmp_path / "warned"
    assert run(out, "time.dt=4e-3", "time.limits=warn", end=0.016) == 0
    err = capsys.readouterr().err
    assert "igcbsph: warning: time.dt = 0.004 s exceeds the CFL limit" in err
    log = (out / "log.txt").read_text()
    assert "exceeds the CFL limit" in log and '"spacing": 0.02' in log and "completed: 4 steps" in log
    with pytest.raises(CaseError, match="time.limits = 'warn'"):
        Simulation(config.load(CASE, [*SETS, "time.dt=4e-3", "time.end=0.016"]), tmp_path / "refused", quiet=True)
