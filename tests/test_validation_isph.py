"""The ISPH core against analytic solutions: Taylor-Green decay and Monaghan's elliptical drop."""

import pytest

from helpers import example_model
from igcbsph.verify.reference import elliptical_drop as drop_axes


def test_elliptical_drop_semi_major_axis():
    """The semi-major axis at t = 0.0076 s within 2 % of the ODE's (1.9445 m).

    l0 = 0.05 m (1,245 particles, 152 steps of 5e-5 s); the axis is the topmost particle plus
    half a spacing, the surface it stands for. Measured -0.55 % at the top and at the bottom
    (within 4 of the bound). The area check tests the ODE's solution alone (measured 4.6e-13).
    """
    cfg, model = example_model("elliptical_drop.toml", "fluid.spacing=0.05")
    while model.time < cfg.time.end - 1e-12:
        model.advance(cfg.time.dt)
    _, b = drop_axes(model.time)
    y = model.particles.x[:, 1]
    assert (y.max() + 0.5 * cfg.fluid.spacing) == pytest.approx(b, rel=0.02)
    assert (-y.min() + 0.5 * cfg.fluid.spacing) == pytest.approx(b, rel=0.02)
    # incompressible: the ellipse keeps the circle's area, a b = R^2
    a, _ = drop_axes(model.time)
    assert a * b == pytest.approx(1.0, rel=1e-6)
