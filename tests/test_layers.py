"""Imports point down the layers, and no module of the package is imported inside a function.

The layers, bottom to top: the errors, the case file, the fluid, the walls, the pressure
system, the bodies, the model's step, the set-up, the driver and its writers, then the
figures, the verification cases and the command line. A module may import from its own
subpackage and from layers below it. An import of the package inside a function hides an upward import from a reader (and
a cycle from Python until it runs); only the command line and the package's API do it, so that
`igcbsph defaults` and the error paths start without loading the numerics (numba). Third-party
imports inside a function (the figures' matplotlib, an optional dependency) are allowed.
"""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "igcbsph"
LAZY_ALLOWED = {"cli", ""}  # the command line and the package's __init__ (see above)
LAYERS = ["errors", "config", "fluid", "walls", "pressure", "bodies", "model", "setup", "run", "plot", "verify", "cli"]


def layer_of(module):
    """The layer of a dotted module name under igcbsph ('walls.ghosts' -> 'walls')."""
    return module.split(".")[0]


def module_name(path):
    return ".".join(path.relative_to(SRC).with_suffix("").parts).removesuffix(".__init__").removesuffix("__init__")


def is_module(dotted):
    """A module or subpackage of igcbsph ('walls.ghosts', 'run'), not a name defined in one."""
    path = SRC / dotted.replace(".", "/")
    return path.with_suffix(".py").exists() or path.is_dir()


def targets(node, package):
    """What an import statement seen from `package` (a list of names) brings in from igcbsph:
    dotted module names, or ':NAME' for a name of the package's own API (its __init__)."""
    if isinstance(node, ast.Import):
        return [a.name.removeprefix("igcbsph").lstrip(".") for a in node.names if a.name.split(".")[0] == "igcbsph"]
    if not node.level:  # an absolute import
        if node.module and node.module.split(".")[0] == "igcbsph":
            return [node.module.removeprefix("igcbsph").lstrip(".")]
        return []
    base = package[: len(package) - (node.level - 1)]
    if node.module:
        return [".".join([*base, node.module])]
    found = []
    for a in node.names:
        dotted = ".".join([*base, a.name])
        found.append(dotted if is_module(dotted) else ".".join(base) if base else f":{a.name}")
    return found


def package_imports(path):
    """(imported module under igcbsph, line, inside a function) for every import of the package."""
    here = module_name(path).split(".") if module_name(path) else []
    package = here if path.name == "__init__.py" else here[:-1]
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                found.extend((t, child.lineno, in_function) for t in targets(child, package))
            visit(child, in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))

    visit(ast.parse(path.read_text()), False)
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
