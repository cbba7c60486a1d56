"""Imports point down: physics and numerics never import the driver, the writers or the CLI."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "igcbsph"
TOP = {"cli", "simulation", "output", "plot"}  # the driver, the writers, the command line


def imports_of(path):
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            names.add((node.module or "").split(".")[0])
            if not node.module:
                names.update(a.name for a in node.names)
    return names


def test_numerics_do_not_import_the_driver_the_writers_or_the_cli():
    for path in SRC.glob("*.py"):
        if path.stem in TOP or path.stem == "__init__":
            continue
        upward = imports_of(path) & TOP
        assert not upward, f"{path.name} imports {sorted(upward)}"


def test_the_writers_do_not_import_the_driver_or_the_cli():
    assert not imports_of(SRC / "output.py") & {"cli", "simulation"}
