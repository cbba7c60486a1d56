"""The case file as a whole: its tables (problem.py, method.py) read once into frozen configuration,
with overrides, and printed with every default."""

import copy
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..errors import CaseError
from .method import IGCB, ISPH, Coupling, Kernel, Poisson, Shifting
from .problem import (
    Body,
    Case,
    Contact,
    Domain,
    Fluid,
    Guard,
    Output,
    Physics,
    Probe,
    Time,
    Wall,
)
from .schema import _toml_value, build, commented, key


@dataclass(frozen=True)
class Config:
    case: Case
    fluid: Fluid
    time: Time
    output: Output
    domain: Domain
    physics: Physics
    kernel: Kernel
    isph: ISPH
    poisson: Poisson
    shifting: Shifting
    igcb: IGCB
    coupling: Coupling
    guard: Guard
    contact: Contact
    wall: tuple[Wall, ...] = key((), "a wall: a mesh of cells, fixed or moving")
    body: tuple[Body, ...] = key((), "a rigid body: a mesh of cells with a density, moved by the fluid")
    probe: tuple[Probe, ...] = key((), "a probe sampled every step into probes.csv: a point or a free-surface gauge")

    def validate(self):
        if not self.fluid.region and not self.body:
            return "fluid: at least one [[fluid.region]] is required (a dry case, without fluid, has a [[body]])"
        return None


def parse_value(text: str):
    """A --set value: TOML syntax (numbers, booleans, [lists], "strings"), else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(table: dict, dotted: str, value, where: str):
    """Set table[a][b][c] = value for dotted 'a.b.c'; a number selects an array-of-tables entry."""
    parts = dotted.split(".")
    node = table
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise CaseError(f"{where}: --set {dotted}: '{part}' is not an index of {len(node)} entries")
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
            continue
        if not isinstance(node, dict):
            raise CaseError(f"{where}: --set {dotted}: '{'.'.join(parts[:k])}' is not a table")
        if last:
            node[part] = value
        else:
            node = node.setdefault(part, {})


def load(source, overrides=()) -> Config:
    """Read, override and validate a case: source is a case file's path or a dict shaped like
    one ({"fluid": {"spacing": 0.01}, ...}); overrides are KEY=VALUE strings (as --set takes
    them) or a dict of dotted keys and values ({"fluid.spacing": 0.01})."""
    if isinstance(source, Mapping):
        table, path = copy.deepcopy(dict(source)), Path("case")
    else:
        path = Path(source)
        try:
            text = path.read_text()
        except FileNotFoundError:
            raise CaseError(f"{path}: case file not found") from None
        except IsADirectoryError:
            raise CaseError(f"{path}: is a folder, not a case file") from None
        except OSError as exc:
            raise CaseError(f"{path}: cannot be read: {exc.strerror}") from None
        try:
            table = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError(f"{path}: malformed TOML: {exc}") from None
    if isinstance(overrides, Mapping):
        for k, v in overrides.items():
            apply_override(table, str(k).strip(), _toml_like(v), str(path))
    else:
        for item in overrides:
            if "=" not in item:
                raise CaseError(f"{path}: --set {item}: expected KEY=VALUE")
            k, v = item.split("=", 1)
            apply_override(table, k.strip(), parse_value(v.strip()), str(path))
    for group in ("wall", "body"):
        for item in table.get(group, []) if isinstance(table.get(group), list) else []:
            mesh = item.get("mesh") if isinstance(item, dict) else None
            if isinstance(mesh, dict) and isinstance(mesh.get("file"), str) and mesh["file"]:
                # mesh files are named relative to the case file
                mesh["file"] = str((path.parent / mesh["file"]).resolve())
    return build(Config, table, f"{path}:")


def dumps(table: dict, prefix: str = "") -> str:
    """A case table (as tomllib reads one) written back as TOML: keys first, then sub-tables,
    then arrays of tables, each entry's sub-tables after its keys."""
    def is_tables(v):
        return isinstance(v, list) and v and all(isinstance(x, dict) for x in v)

    lines = [f"{k} = {_toml_value(_toml_like(v))}" for k, v in table.items() if not isinstance(v, dict) and not is_tables(v)]
    for k, v in table.items():
        if isinstance(v, dict):
            lines += ["", f"[{prefix}{k}]", dumps(v, f"{prefix}{k}.")]
        elif is_tables(v):
            for entry in v:
                lines += ["", f"[[{prefix}{k}]]", dumps(entry, f"{prefix}{k}.")]
    return "\n".join(line for line in lines if line is not None).strip("\n") + ("\n" if not prefix else "")


def _toml_like(v):
    """A Python value as TOML would have given it: tuples and arrays as lists."""
    if isinstance(v, (tuple, list)) or hasattr(v, "tolist"):
        v = v.tolist() if hasattr(v, "tolist") else v
        return [_toml_like(x) for x in v] if isinstance(v, (tuple, list)) else v
    return v


def defaults_text() -> str:
    head = "# igcbsph case file: every key with its default. SI units throughout.\n"
    examples = {"time.dt": 5.0e-4, "time.end": 1.0, "output.every": 0.05}
    return head + commented(Config, examples=examples) + "\n"
