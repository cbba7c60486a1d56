"""Every example case file is valid and builds (the figures they produce are tested elsewhere)."""

import pytest

from helpers import EXAMPLES
from igcbsph import config
from igcbsph.setup.build import build_model

CASES = sorted(p.name for p in EXAMPLES.glob("*.toml"))


def test_the_examples_are_there():
    assert {"cylinder_drop.toml", "taylor_green.toml", "elliptical_drop.toml", "hydrostatic_tank.toml"} <= set(CASES)


@pytest.mark.parametrize("name", CASES)
def test_example_loads_and_builds(name):
    cfg = config.load(EXAMPLES / name)
    # coarser than the example (the spacing doubled) to keep this quick; walls stay r_e thick
    model = build_model(config.load(EXAMPLES / name, [f"fluid.spacing={2 * cfg.fluid.spacing}", "fluid.relaxation_steps=5"]))
    assert model.particles.n > 0
    assert cfg.time.dt <= cfg.time.end and cfg.output.every > 0


PHYSICS_TABLES = {"case", "fluid", "wall", "body", "domain", "physics", "time", "output", "probe", "guard"}


@pytest.mark.parametrize("name", CASES)
def test_example_holds_only_physics(name):
    """A case file states the problem: geometry, fluid, gravity, time, output, probes. The
    method (kernel, isph, igcb, shifting, poisson, coupling) is the solver's default, one for
    every case."""
    import tomllib

    tables = set(tomllib.loads((EXAMPLES / name).read_text()))
    assert tables <= PHYSICS_TABLES, f"{name} sets {sorted(tables - PHYSICS_TABLES)}"
