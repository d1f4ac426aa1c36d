"""Forces. To add one: write a small class in a module here (see unary.py),
decorate it with `@register_force("name")`, and import the module below."""
from .base import FORCES, ParamsModel, UnaryForce, register_force
from . import unary  # noqa: F401  (registers gravity, drag, wind)
from .springs import Springs, build_springs

__all__ = ["FORCES", "ParamsModel", "UnaryForce", "register_force", "Springs", "build_springs"]
