"""Every example case file is valid, builds and runs (the figures they produce are tested elsewhere)."""

import numpy as np
import pytest

from helpers import EXAMPLES, audited_step
from igcbsph import config
from igcbsph.setup.build import build_model

CASES = sorted(p.name for p in EXAMPLES.glob("*.toml"))


def coarse(name, *overrides):
    """The example coarser than it is (the spacing doubled, 5 relaxation steps) to keep the tests
    quick; walls stay r_e thick."""
    cfg = config.load(EXAMPLES / name)
    return config.load(EXAMPLES / name, [f"fluid.spacing={2 * cfg.fluid.spacing}", "fluid.relaxation_steps=5", *overrides])


def test_the_examples_are_there():
    """The examples the docs and other tests name are packaged."""
    assert {"cylinder_drop.toml", "taylor_green.toml", "elliptical_drop.toml", "hydrostatic_tank.toml"} <= set(CASES)


@pytest.mark.parametrize("name", CASES)
def test_example_loads_and_builds(name):
    """The case file loads and, coarsened, builds a model with fluid in it (but for the dry cases,
    bodies and walls only); dt <= end, output > 0."""
    cfg = config.load(EXAMPLES / name)
    model = build_model(coarse(name))
    assert model.particles.n > 0 or (not cfg.fluid.region and model.dynamic_bodies)
    assert cfg.time.dt <= cfg.time.end and cfg.output.every > 0


PHYSICS_TABLES = {"case", "fluid", "wall", "body", "domain", "physics", "time", "output", "probe", "guard", "contact"}


@pytest.mark.parametrize("name", CASES)
def test_example_holds_only_physics(name):
    """A case file states the problem: geometry, fluid, gravity, contact, time, output, probes. The
    method (kernel, isph, igcb, shifting, poisson, coupling) is the solver's default, one for
    every case."""
    import tomllib

    tables = set(tomllib.loads((EXAMPLES / name).read_text()))
    assert tables <= PHYSICS_TABLES, f"{name} sets {sorted(tables - PHYSICS_TABLES)}"


# -- every example runs ---------------------------------------------------------------------

STEPS = 15
AUDIT = 1e-10  # the momentum audit's tolerance, of the sum of the magnitudes it balances

# every example as it is, and the submerged body released at once and heavier (as it is, it is
# held for the first 0.5 s, so over these steps it does not move)
RUNS = [pytest.param(name, (), id=name.removesuffix(".toml")) for name in CASES] + [
    pytest.param("submerged_body.toml", ("body.0.release=0", "body.0.density=1200"), id="submerged_body-released"),
]


@pytest.mark.parametrize("name, overrides", RUNS)
def test_example_runs_finite_inside_and_conserving_momentum(name, overrides):
    """The coarsened example runs 15 steps of its dt. After every step: x, u, p and rho are
    finite, every particle is inside [domain.lower, domain.upper], and the momentum of the fluid
    and the dynamic bodies changed by dt (weight - force on the walls and prescribed bodies +
    internal force) (audited_step), to 1e-10 of the sum of the magnitudes balanced."""
    cfg = coarse(name, *overrides)
    model = build_model(cfg)
    P = model.particles
    lower, upper = np.array(cfg.domain.lower), np.array(cfg.domain.upper)
    for step in range(1, STEPS + 1):
        change, expected, scale = audited_step(cfg, model)
        for field in ("x", "u", "p", "rho"):
            assert np.isfinite(getattr(P, field)).all(), f"step {step}: {field} is not finite"
        out = np.any((P.x < lower) | (P.x > upper), axis=1)
        assert not out.any(), f"step {step}: {int(out.sum())} particles outside the domain, e.g. {P.x[np.argmax(out)]}"
        residual = np.abs(change - expected).max()
        assert residual <= AUDIT * scale, (
            f"step {step}: d(momentum) = {change}, dt (external + internal force) = {expected}, "
            f"residual {residual:.3e} = {residual / scale:.2e} of {scale:.3e}"
        )
