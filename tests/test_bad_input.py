"""Every class of bad input, through the command line as a subprocess: one line on stderr
naming the file, key or cell, exit code 2, no traceback, and no run started."""

from pathlib import Path

import pytest
from helpers import igcbsph

ROOT = Path(__file__).resolve().parents[1]

TANK = """
[case]
name = "tank"

[fluid]
spacing = 0.05

[[fluid.region]]
shape = "rectangle"
lower = [0.0, 0.0]
size = [1.0, 0.5]

[[wall]]
name = "tank"
[wall.mesh]
type = "tank"
lower = [0.0, 0.0]
size = [1.0, 1.0]

[[body]]
name = "log"
density = 500.0
[body.mesh]
type = "disk"
center = [0.5, 0.75]
radius = 0.1

[domain]
lower = [-1.0, -1.0]
upper = [2.0, 2.0]

[time]
dt = 1e-3
end = 2e-3

[output]
every = 1e-3
"""

GMSH_WALL = """
[[wall]]
name = "plate"
[wall.mesh]
type = "gmsh"
file = "{file}"
group = "wall"
"""

MSH = (
    "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n"
    '$PhysicalNames\n1\n2 1 "wall"\n$EndPhysicalNames\n'
    "$Nodes\n6\n1 0 0 0\n2 1 0 0\n3 2 0 0\n4 0 1 0\n5 1 1 0\n6 2 1 0\n$EndNodes\n"
    "$Elements\n2\n1 {a}\n2 {b}\n$EndElements\n"
)
QUAD = "3 2 1 1 1 2 5 4"




def one_line(proc, code=2):
    assert proc.returncode == code, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    return lines[0]


def case_file(tmp_path, text):
    path = tmp_path / "case.toml"
    path.write_text(text)
    return path


def msh(tmp_path, a=QUAD, b="3 2 1 1 2 3 6 5"):
    path = tmp_path / "plate.msh"
    path.write_text(MSH.format(a=a, b=b))
    return path


BAD = {  # name: (case text, words the message holds)
    "unknown key": (TANK.replace("density = 500.0", "densty = 500.0"), ["body[0].densty: unknown key (did you mean 'density'?)"]),
    "wrong type": (TANK.replace("end = 2e-3", "end = 'soon'"), ["time.end: expected a number"]),
    "zero density": (TANK.replace("density = 500.0", "density = 0.0"), ["body[0].density: must be > 0"]),
    "negative spacing": (TANK.replace("spacing = 0.05", "spacing = -0.05"), ["fluid.spacing: must be > 0"]),
    "negative viscosity": (TANK.replace("spacing = 0.05", "spacing = 0.05\nviscosity = -1.0"), ["fluid.viscosity: must be >= 0"]),
    "dt beyond the CFL limit": (TANK.replace("dt = 1e-3\nend = 2e-3", "dt = 0.05\nend = 0.1"),
                                ["time.dt = 0.05 s exceeds the CFL limit", "time.limits = 'warn'"]),
    "dt beyond the viscous limit": (TANK.replace("spacing = 0.05", "spacing = 0.05\nviscosity = 1.0"),
                                    ["exceeds the viscous limit"]),
    "region outside the tank": (TANK.replace("size = [1.0, 0.5]", "size = [1.2, 0.5]"),
                                ["fluid.region[0]", "reaches outside the tank 'tank'"]),
    "body overlapping a wall": (TANK.replace("center = [0.5, 0.75]", "center = [0.05, 0.75]"), ["body 'log' overlaps 'tank' at the start"]),
    "degenerate gauge": (TANK + "\n[[probe]]\nname = 'g'\ntype = 'gauge'\nstart = [0.5, 0.1]\nend = [0.5, 0.1]\n",
                         ["probe[0]", "a gauge needs start and end apart"]),
    "held body with a velocity": (TANK.replace("density = 500.0", "density = 500.0\nrelease = 0.5\nvelocity = [0.0, -1.0]"),
                                  ["body[0]", "starts at rest"]),
    "malformed TOML": (TANK.replace("[case]", "[case"), ["malformed TOML"]),
    "periodic box narrower than the kernel": (
        TANK.replace("upper = [2.0, 2.0]", "upper = [2.0, 2.0]\nperiodic = [true, false]").replace("spacing = 0.05", "spacing = 0.5")
        + "\n[kernel]\nradius = 3.3\n",  # the message names 2 r_e, whatever the default radius
        ["domain: periodic in x over 3 m, shorter than 2 r_e = 3.3 m"],
    ),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_case(tmp_path, name):
    text, words = BAD[name]
    path = case_file(tmp_path, text)
    line = one_line(igcbsph("run", path, "--out", tmp_path / "out", "--quiet", cwd=tmp_path))
    assert line.startswith("igcbsph: error: ")
    for w in words:
        assert w in line, line
    assert not (tmp_path / "out" / "run.json").exists() and not (tmp_path / "out" / "checkpoint.npz").exists()


@pytest.mark.parametrize(
    "name, mesh, words",
    [
        ("missing", None, ["nowhere.msh", "not found"]),
        ("unreadable", "garbage", ["plate.msh", "cannot be read"]),
        ("unsupported cell type", ("16 2 1 1 1 3 6 4 2 6 5 4", QUAD), ["plate.msh", "quad8", "only quad (quad4) and triangle (tri3)"]),
        ("inverted cell", (QUAD, "3 2 1 1 2 5 6 3"), ["plate.msh", "cell 1 is inverted"]),
    ],
)
def test_bad_mesh_file(tmp_path, name, mesh, words):
    if mesh is None:
        file = "nowhere.msh"
    elif mesh == "garbage":
        (tmp_path / "plate.msh").write_text("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0\n")
        file = "plate.msh"
    else:
        msh(tmp_path, *mesh)
        file = "plate.msh"
    path = case_file(tmp_path, TANK + GMSH_WALL.format(file=file))
    line = one_line(igcbsph("run", path, "--out", tmp_path / "out", "--quiet", cwd=tmp_path))
    for w in words:
        assert w in line, line


def test_dt_warning_proceeds_when_asked(tmp_path):
    path = case_file(tmp_path, TANK.replace("dt = 1e-3\nend = 2e-3", "dt = 0.05\nend = 0.1\nlimits = 'warn'"))
    proc = igcbsph("run", path, "--out", tmp_path / "out", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.startswith("igcbsph: warning: time.dt = 0.05 s exceeds the CFL limit")
    assert (tmp_path / "out" / "run.json").exists()


def test_output_folder_with_a_run_resume_without_a_checkpoint_and_bad_flags(tmp_path):
    path = case_file(tmp_path, TANK)
    out = tmp_path / "out"
    assert igcbsph("run", path, "--out", out, "--quiet", cwd=tmp_path).returncode == 0
    line = one_line(igcbsph("run", path, "--out", out, "--quiet", cwd=tmp_path))
    assert str(out) in line and "holds the results of another run" in line and "--overwrite" in line
    (out / "checkpoint.npz").unlink()
    line = one_line(igcbsph("run", path, "--resume", out, "--quiet", cwd=tmp_path))
    assert "checkpoint.npz: no checkpoint to resume from" in line
    line = one_line(igcbsph("run", path, "--resume", tmp_path / "none", cwd=tmp_path))
    assert "no such output folder to resume" in line
    line = one_line(igcbsph("run", path, "--out", tmp_path / "o2", "--max-wall-time", "-5", cwd=tmp_path))
    assert "--max-wall-time -5: must be > 0" in line
    (out / "checkpoint.npz").write_bytes(b"not a zip")
    line = one_line(igcbsph("run", path, "--resume", out, cwd=tmp_path))
    assert "unreadable checkpoint" in line
