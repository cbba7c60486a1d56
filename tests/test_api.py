"""The Python API: load_case (a file or a dict, with dotted overrides), Simulation(case, out)
with .run(), .step() and .model, and read_results; the README's example as printed."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import igcbsph

ROOT = Path(__file__).resolve().parents[1]
COARSE = {"fluid.spacing": 0.04, "fluid.relaxation_steps": 5, "time.end": 0.02, "output.every": 0.01}


def test_load_case_takes_dotted_overrides_as_python_values():
    case = igcbsph.load_case(igcbsph.example(), {"fluid.spacing": 0.01, "body.0.density": 600, "physics.gravity": (0.0, -9.81)})
    assert case.fluid.spacing == 0.01 and case.body[0].density == 600.0
    assert tuple(case.physics.gravity) == (0.0, -9.81)
    with pytest.raises(igcbsph.CaseError, match="fluid.spacin"):
        igcbsph.load_case(igcbsph.example(), {"fluid.spacin": 0.01})


def test_load_case_builds_a_case_from_a_dict_and_reads_it_as_the_file_does(tmp_path):
    """A case written as a dict gives the same typed case as the same case in a TOML file."""
    table = {
        "case": {"name": "box"},
        "fluid": {"spacing": 0.05, "region": [{"shape": "rectangle", "lower": [0.0, 0.0], "size": [0.5, 0.3]}]},
        "wall": [{"name": "tank", "mesh": {"type": "tank", "lower": [0.0, 0.0], "size": [0.5, 0.5]}}],
        "domain": {"lower": [-0.5, -0.5], "upper": [1.0, 1.0]},
        "time": {"dt": 1e-3, "end": 0.01},
        "output": {"every": 0.005},
    }
    text = """
[case]
name = "box"
[fluid]
spacing = 0.05
[[fluid.region]]
shape = "rectangle"
lower = [0.0, 0.0]
size = [0.5, 0.3]
[[wall]]
name = "tank"
mesh = { type = "tank", lower = [0.0, 0.0], size = [0.5, 0.5] }
[domain]
lower = [-0.5, -0.5]
upper = [1.0, 1.0]
[time]
dt = 1e-3
end = 0.01
[output]
every = 0.005
"""
    (tmp_path / "box.toml").write_text(text)
    assert igcbsph.load_case(table) == igcbsph.load_case(tmp_path / "box.toml")
    assert table["fluid"]["spacing"] == 0.05  # the caller's dict is left as it was
    with pytest.raises(igcbsph.CaseError, match="time"):
        igcbsph.load_case({k: v for k, v in table.items() if k != "time"})


def test_steps_one_at_a_time_equal_a_run(tmp_path):
    """Simulation.step() taken to the end leaves the same bodies table and final state as run()."""
    case = igcbsph.load_case(igcbsph.example(), COARSE)
    a = igcbsph.Simulation(case, out=tmp_path / "run", quiet=True)
    stats = a.run()
    assert stats.status == "completed"
    b = igcbsph.Simulation(case, out=tmp_path / "steps", quiet=True)
    heights = []
    while not b.finished:
        b.step()
        heights.append(b.model.bodies[0].x[1])
    assert len(heights) == a.stats.steps == 40
    assert np.array_equal(a.model.particles.x, b.model.particles.x)
    assert (tmp_path / "run" / "bodies.csv").read_bytes() == (tmp_path / "steps" / "bodies.csv").read_bytes()
    res = igcbsph.read_results(tmp_path / "steps")
    assert np.allclose(res.bodies["cylinder"].y, heights, rtol=0, atol=1e-11)
    assert res.run["status"] == "completed"
    with pytest.raises(igcbsph.RunFailure, match="has ended"):
        b.step()


def test_a_second_run_into_the_same_folder_is_refused_unless_overwritten(tmp_path):
    case = igcbsph.load_case(igcbsph.example(), COARSE)
    igcbsph.Simulation(case, out=tmp_path, quiet=True).run()
    with pytest.raises(igcbsph.CaseError, match="holds the results of another run"):
        igcbsph.Simulation(case, out=tmp_path, quiet=True)
    assert igcbsph.Simulation(case, out=tmp_path, quiet=True, overwrite=True).run().status == "completed"


def test_an_unknown_example_names_the_ones_there_are():
    with pytest.raises(igcbsph.CaseError, match="cylinder_drop.toml"):
        igcbsph.example("nothing.toml")


def readme_example():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Python API.*?```python\n(.*?)```", text, re.S)
    assert block, "README: no Python example under '## Python API'"
    return block.group(1)


def test_the_readme_example_runs_as_printed(tmp_path):
    """The README's example, run as printed (in its own folder, figures without a display),
    leaves its figure and the run it plots."""
    code = readme_example()
    assert len(code.strip().splitlines()) <= 20
    (tmp_path / "example.py").write_text(code)
    r = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, capture_output=True, text=True,
                       env=dict(os.environ, MPLBACKEND="Agg"), timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    pngs = list(tmp_path.rglob("*.png"))
    assert pngs and pngs[0].stat().st_size > 1000
    assert igcbsph.read_results(next(tmp_path.rglob("run.json")).parent).run["status"] == "completed"
