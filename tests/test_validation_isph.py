"""The ISPH core against analytic solutions: Taylor-Green decay and Monaghan's elliptical drop."""

import numpy as np
import pytest

from helpers import example_model
from igcbsph.verify.reference import elliptical_drop as drop_axes


@pytest.mark.slow
def test_taylor_green_decay_rate():
    """Max speed decays as exp(-8 pi^2 t / Re), rate 0.7896 1/s at Re = 100, within 3 %.

    50 x 50 particles (l0 = 0.02, dt = 0.002 s, 500 steps): the coarsest lattice at which the
    kernel (r_e = 3.65 l0 = 0.073) still resolves the vortex (wavelength 1) well; it runs in about
    half a minute. On the defaults, shifting scaled by the largest speed, the rate is -0.9 % off
    (measured 0.7822 1/s, within 4 of the bound; +7.7 % at A = 2; Lind's |u_i| form: +83 % at
    A = 2, +19 % at A = 6; without shifting the lattice collapses by t = 0.3 s).
    """
    cfg, model = example_model("taylor_green.toml", "fluid.spacing=0.02", "time.dt=0.002")
    t, speed = [0.0], [np.linalg.norm(model.particles.u, axis=1).max()]
    while model.time < cfg.time.end - 1e-9:
        model.advance(cfg.time.dt)
        t.append(model.time)
        speed.append(np.linalg.norm(model.particles.u, axis=1).max())
    rate = -np.polyfit(t, np.log(speed), 1)[0]
    assert rate == pytest.approx(8 * np.pi**2 / 100, rel=0.03)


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
