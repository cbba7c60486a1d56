"""Imports point down the layers, and no module of the package is imported inside a function.

The layers, bottom to top: the errors, the case file, the fluid, the walls, the pressure
system, the bodies, the model's step, the set-up, the driver and its writers, then the
figures and the command line. A module may import from its own subpackage and from layers
below it. An import of the package inside a function hides an upward import from a reader (and
a cycle from Python until it runs); only the command line and the package's API do it, so that
`igcbsph defaults` and the error paths start without loading the numerics (numba). Third-party
imports inside a function (the figures' matplotlib, an optional dependency) are allowed.
"""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "igcbsph"
LAZY_ALLOWED = {"cli", ""}  # the command line and the package's __init__ (see above)
LAYERS = ["errors", "config", "fluid", "walls", "pressure", "bodies", "model", "setup", "run", "plot", "cli"]


def layer_of(module):
    """The layer of a dotted module name under igcbsph ('walls.ghosts' -> 'walls')."""
    return module.split(".")[0]


def module_name(path):
    return ".".join(path.relative_to(SRC).with_suffix("").parts).removesuffix(".__init__").removesuffix("__init__")


def package_imports(path):
    """(imported module under igcbsph, line, inside a function) for every import of the package."""
    tree = ast.parse(path.read_text())
    here = module_name(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            nested = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package[: len(package) - (child.level - 1)] if child.level > 1 else package
                    target = [p for p in base if p] + ([child.module] if child.module else [])
                    target = ".".join(target)
                    if child.module:
                        found.append((target, child.lineno, in_function))
                    else:
                        for a in child.names:
                            dotted = f"{target}.{a.name}" if target else a.name
                            # a name of the package's own API (its __init__), not a module
                            is_module = (SRC / dotted.replace(".", "/")).with_suffix(".py").exists() or (SRC / dotted.replace(".", "/")).is_dir()
                            found.append((dotted if is_module else (target or "") + (f":{a.name}" if not target else ""), child.lineno, in_function))
                elif child.module and child.module.split(".")[0] == "igcbsph":
                    found.append((child.module.removeprefix("igcbsph").lstrip("."), child.lineno, in_function))
            elif isinstance(child, ast.Import):
                found.extend((a.name.removeprefix("igcbsph").lstrip("."), child.lineno, in_function)
                             for a in child.names if a.name.split(".")[0] == "igcbsph")
            visit(child, nested)

    visit(tree, False)
    return found


def modules():
    return [p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts]


def test_every_module_belongs_to_a_layer():
    for path in modules():
        name = module_name(path)
        if name:
            assert layer_of(name) in LAYERS, f"{path.relative_to(SRC)} is in no layer of {LAYERS}"


def test_imports_point_down_the_layers():
    for path in modules():
        name = module_name(path)
        if not name:  # the package's own __init__ (the API) sits above everything
            continue
        rank = LAYERS.index(layer_of(name))
        for target, line, _ in package_imports(path):
            if target in ("", "__version__", ":__version__"):  # the version, from the package's top
                continue
            if target.startswith(":"):  # the package's API (Simulation, example, ...): only the CLI sits on it
                assert layer_of(name) == "cli", f"{path.relative_to(SRC)}:{line} imports {target[1:]} from the package's API"
                continue
            other = layer_of(target)
            assert other in LAYERS, f"{path.relative_to(SRC)}:{line} imports {target}, in no layer"
            assert LAYERS.index(other) <= rank, (
                f"{path.relative_to(SRC)}:{line} ({layer_of(name)}) imports {target} ({other}), a layer above it")


def test_no_package_import_inside_a_function():
    for path in modules():
        if module_name(path) in LAZY_ALLOWED or layer_of(module_name(path)) in LAZY_ALLOWED:
            continue
        lazy = [(t, line) for t, line, inside in package_imports(path) if inside]
        assert not lazy, f"{path.relative_to(SRC)} imports {lazy[0][0]} inside a function (line {lazy[0][1]})"


def test_the_checker_sees_an_upward_and_a_lazy_import(tmp_path):
    """The two rules above can fail: a module importing the driver inside a function trips both."""
    global SRC
    fake = tmp_path / "igcbsph"
    (fake / "fluid").mkdir(parents=True)
    (fake / "fluid" / "bad.py").write_text("def f():\n    from ..run import simulation\n")
    saved, SRC = SRC, fake
    try:
        found = package_imports(fake / "fluid" / "bad.py")
        assert found == [("run", 2, True)]
        try:
            test_imports_point_down_the_layers()
        except AssertionError as exc:
            assert "a layer above it" in str(exc)
        else:
            raise AssertionError("the upward import was not caught")
        try:
            test_no_package_import_inside_a_function()
        except AssertionError as exc:
            assert "inside a function" in str(exc)
        else:
            raise AssertionError("the import inside a function was not caught")
    finally:
        SRC = saved
