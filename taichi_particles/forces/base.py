"""Force objects (Witkin & Baraff): each adds into the particle's force accumulator.

Kinds, which decide where the system evaluates them:
- "unary": depends only on the particle's own state (gravity, drag, wind).
  Its `force` is inlined into the integrator's per-particle loop, so a scene
  with only unary forces runs one fused loop per stage.
- "nary": couples particles (springs). Gathered per particle into the
  accumulator field `state.f` in a pass before the integrator's loop.
- "spatial" (roadmap): neighbours found through a spatial grid.
"""

import taichi as ti

from ..params import Parametric, ParamsModel
from ..registry import registry

FORCES, register_force = registry("type_name")
"""Force types usable in `[[forces]]` entries, by name; `@register_force("name")` adds one."""


class UnaryForce(Parametric):
    """A force on each particle from its own state. Subclasses define `Params`
    and `force(self, i, x, v, m)` returning the force vector [N]."""

    kind = "unary"

    @ti.func
    def force(self, i, x, v, m):
        raise NotImplementedError


__all__ = ["FORCES", "register_force", "UnaryForce", "ParamsModel"]
