"""Colliders: a `Params` model and two @ti.funcs, called by the particle system:

- `contact_force(x, v, f) -> f`: resting contact, applied to the total force f [N]
  in every derivative evaluation;
- `respond(x, v) -> (x, v)`: collision response after each step.

`@register_collider("name")` makes one usable as `[[colliders]] type = "name"`.
"""
import taichi as ti

from ..params import Parametric
from ..registry import registry

COLLIDERS, register_collider = registry("type_name")
"""Collider types usable in `[[colliders]]` entries; `@register_collider("name")` adds one."""


class Collider(Parametric):
    @classmethod
    def floor_height(cls, params) -> float | None:
        """Height [m] to draw a floor at, if this collider is a horizontal floor; else None."""
        return None

    @ti.func
    def contact_force(self, x, v, f):
        return f

    @ti.func
    def respond(self, x, v):
        return x, v
