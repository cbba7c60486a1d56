"""igcbsph: stabilized ISPH with finite-element mesh walls and rigid bodies (IGCB model), in 2D."""

__version__ = "0.1.0"
