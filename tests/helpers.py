"""Shared helpers of the validation tests: load an example, step it, measure."""

from pathlib import Path

import numpy as np

from igcbsph import config
from igcbsph.simulation import build_model
from igcbsph.surface import inside

EXAMPLES = Path(__file__).resolve().parents[1] / "src" / "igcbsph" / "examples"


def example_model(name, *overrides):
    cfg = config.load(EXAMPLES / name, list(overrides))
    return cfg, build_model(cfg)


def particles_inside_parts(model):
    """Number of fluid particles inside any wall or body cell now."""
    B = model.boundary
    return sum(int(inside(model.particles.x, B.part_segments(p)).sum()) for p in B.parts)
