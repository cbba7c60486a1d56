"""Reading TOML tables into frozen, typed dataclasses: types, ranges, unknown keys, defaults text."""

import dataclasses
import difflib
import types
import typing
from dataclasses import MISSING, field

from ..errors import CaseError

REQUIRED = MISSING


def key(default=REQUIRED, doc="", *, check=None, choices=None, default_factory=MISSING):
    """A case-file key: its default, one line of documentation and its validation."""
    meta = {"doc": doc, "check": check, "choices": choices}
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


def positive(v):
    return None if v > 0 else "must be > 0"


def non_negative(v):
    return None if v >= 0 else "must be >= 0"


def in_range(lo, hi):
    def check(v):
        return None if lo <= v <= hi else f"must be in [{lo}, {hi}]"

    return check


def each(check):
    def check_all(v):
        for x in v:
            msg = check(x)
            if msg:
                return msg
        return None

    return check_all


def _type_name(t):
    origin = typing.get_origin(t)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(t) if a is not type(None))
    if origin is tuple:
        args = typing.get_args(t)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {_type_name(args[0])}"
        return f"list of {len(args)} {_type_name(args[0])}s"
    if dataclasses.is_dataclass(t):
        return "table"
    return {float: "number", int: "integer", str: "string", bool: "true/false"}.get(t, str(t))


def _convert(value, t, where):
    """Value from TOML to type t, or a CaseError naming where."""
    origin = typing.get_origin(t)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(t) if a is not type(None)]
        if value is None and type(None) in typing.get_args(t):
            return None
        for a in args:
            try:
                return _convert(value, a, where)
            except CaseError:
                continue
        raise CaseError(f"{where}: expected {_type_name(t)}, got {value!r}")
    if origin is tuple:
        args = typing.get_args(t)
        if not isinstance(value, (list, tuple)):
            raise CaseError(f"{where}: expected {_type_name(t)}, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{k}]") for k, v in enumerate(value))
        if len(value) != len(args):
            raise CaseError(f"{where}: expected {_type_name(t)}, got {len(value)} values")
        return tuple(_convert(v, a, f"{where}[{k}]") for k, (v, a) in enumerate(zip(value, args)))
    if dataclasses.is_dataclass(t):
        if not isinstance(value, dict):
            raise CaseError(f"{where}: expected a table, got {value!r}")
        return build(t, value, where)
    if t is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise CaseError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if t is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise CaseError(f"{where}: expected an integer, got {value!r}")
        return value
    if t is bool:
        if not isinstance(value, bool):
            raise CaseError(f"{where}: expected true or false, got {value!r}")
        return value
    if t is str:
        if not isinstance(value, str):
            raise CaseError(f"{where}: expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported schema type {t}")


def build(cls, table: dict, where: str):
    """An instance of dataclass cls from a TOML table; where is 'file: key.path' for messages."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for name in table:
        if name not in fields:
            near = difflib.get_close_matches(name, list(fields), n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise CaseError(f"{_join(where, name)}: unknown key{hint}")
    values = {}
    for name, f in fields.items():
        path = _join(where, name)
        if name in table:
            v = _convert(table[name], hints[name], path)
        elif f.default is not MISSING:
            v = f.default
        elif f.default_factory is not MISSING:
            v = f.default_factory()
        elif dataclasses.is_dataclass(hints[name]):
            v = build(hints[name], {}, path)
        else:
            raise CaseError(f"{path}: required key is missing")
        choices = f.metadata.get("choices")
        if choices and v is not None and v not in choices:
            raise CaseError(f"{path}: {v!r} is not one of {', '.join(map(repr, choices))}")
        check = f.metadata.get("check")
        if check and v is not None:
            msg = check(v)
            if msg:
                raise CaseError(f"{path}: {msg}, got {v!r}")
        values[name] = v
    obj = cls(**values)
    post = getattr(obj, "validate", None)
    if post:
        msg = post()
        if msg:
            raise CaseError(f"{where}: {msg}")
    return obj


def _join(where, name):
    if where.endswith(": ") or where.endswith(":"):
        return f"{where.rstrip()} {name}" if where.endswith(":") else f"{where}{name}"
    return f"{where}.{name}"


def to_dict(obj):
    """Plain dict of a config dataclass (for run.json and the log)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple):
        return [to_dict(v) for v in obj]
    return obj


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def commented(cls, prefix="", examples=None) -> str:
    """A commented TOML text of every key of cls with its default (igcbsph defaults)."""
    examples = examples or {}
    hints = typing.get_type_hints(cls)
    scalars, tables, arrays = [], [], []
    for f in dataclasses.fields(cls):
        t = hints[f.name]
        sub = _table_type(t)
        doc = f.metadata.get("doc", "")
        if sub is not None and typing.get_origin(t) is tuple:
            arrays.append((f.name, sub, doc))
        elif sub is not None:
            tables.append((f.name, sub, doc))
        else:
            scalars.append((f, t, doc))
    out = []
    for f, t, doc in scalars:
        choices = f.metadata.get("choices")
        note = f" [{_type_name(t)}" + (f"; one of {', '.join(map(str, choices))}" if choices else "") + "]"
        out.append(f"# {doc}{note}")
        if f.default is MISSING and f.default_factory is MISSING:
            ex = examples.get(prefix + f.name)
            out.append(f"{f.name} = {_toml_value(ex)}  # required" if ex is not None else f"# {f.name} = ...  # required")
        else:
            d = f.default if f.default is not MISSING else f.default_factory()
            out.append(f"{f.name} = {_toml_value(d)}" if d is not None else f"# {f.name} =   (not set)")
    for name, sub, doc in tables:
        out.append("")
        out.append(f"[{prefix}{name}]" + (f"  # {doc}" if doc else ""))
        out.append(commented(sub, prefix + name + ".", examples))
    for name, sub, doc in arrays:
        out.append("")
        out.append(f"# [[{prefix}{name}]]  # {doc} (repeat the table for each one)")
        body = commented(sub, prefix + name + ".", examples)
        out.extend("# " + line if line and not line.startswith("#") else line for line in body.splitlines())
    return "\n".join(out)


def _table_type(t):
    if dataclasses.is_dataclass(t):
        return t
    if typing.get_origin(t) is tuple:
        args = typing.get_args(t)
        if len(args) == 2 and args[1] is Ellipsis and dataclasses.is_dataclass(args[0]):
            return args[0]
    return None
