"""Initial fields given in the case file as formulas of x, y (and t), evaluated with numpy."""

import numpy as np

from ..errors import CaseError

_NAMES = {
    name: getattr(np, name)
    for name in ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "sinh", "cosh", "arctan2", "pi", "where")
}


def evaluate(expr, x, y, where, t=0.0):
    """expr (a number or a formula string) at the points (x, y) as a float64 array."""
    if isinstance(expr, (int, float)):
        return np.full(np.shape(x), float(expr))
    try:
        code = compile(expr, where, "eval")
        for name in code.co_names:
            if name not in _NAMES and name not in ("x", "y", "t"):
                raise CaseError(f"{where}: unknown name '{name}' in formula {expr!r} (use x, y, t, pi, sin, cos, exp, sqrt, ...)")
        with np.errstate(all="ignore"):
            v = eval(code, {"__builtins__": {}}, {**_NAMES, "x": x, "y": y, "t": t})
    except CaseError:
        raise
    except Exception as exc:  # a formula the user wrote: report it, do not trace it
        raise CaseError(f"{where}: cannot evaluate formula {expr!r}: {exc}") from None
    v = np.broadcast_to(np.asarray(v, dtype=np.float64), np.shape(x)).copy()
    if not np.all(np.isfinite(v)):
        raise CaseError(f"{where}: formula {expr!r} gives non-finite values")
    return v
