"""The case file: its schema, read once into frozen typed tables (load) and printed with its defaults."""

from .case import Config, apply_override, defaults_text, load, parse_value
from .method import IGCB, Coupling, Poisson
from .problem import Body, Region

__all__ = ["IGCB", "Body", "Config", "Coupling", "Poisson", "Region", "apply_override", "defaults_text", "load", "parse_value"]
