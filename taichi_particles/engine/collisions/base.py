"""Colliders: a `Params` model and two @ti.funcs, called by the particle system:

- `contact_force(i, x, v, f, r) -> f`: resting contact, applied to the total force f [N]
  in every derivative evaluation;
- `respond(i, x, v, r) -> (x, v)`: collision response after each step;

with i the particle's slot, x [m], v [m/s] its centre and velocity and r [m] its radius: the
surface the centre meets is the collider's surface offset by r, so a ball rests
with its centre r above a floor.

`SurfaceCollider` holds Witkin & Baraff's point-plane rules generalised to any
surface with a signed distance: a subclass gives `nearest(i, x) -> (D, N)`, the
signed distance D [m] of x from the surface (> 0 on the free side) and the unit
normal N (pointing to the free side) at the closest point. With d = D − r,
v_N = (N·v) N, v_T = v − v_N:

- collision when d < ε and N·v < 0: v' = −k_r v_N + v_T; a rebound slower than
  ε is zeroed and the particle put on the surface (x −= d N), so it comes to
  rest instead of bouncing forever or hovering within ε;
- penetration (d < 0) is always resolved, x −= d N, moving or not;
- contact when |d| < ε, |N·v| < ε and N·f < 0: the surface pushes back with
  f_c = −(N·f) N and friction f_f = −k_f (−N·f) v_T.

Each collider class can also say what to draw (`surface`) and what the auto
camera should see (`extent`). `@register_collider("name")` makes one usable as
`[[colliders]] type = "name"`. Colliders read their parameters as `self.param("name", i)`,
particle i's world's value (batched worlds, params.py; the 0-d field in a single world).
"""
import numpy as np
import taichi as ti
from pydantic import Field

from ... import registry
from ...registry import COLLIDERS  # noqa: F401  (the package hands it on)
from ...types import Real
from ..params import Parametric, ParamsModel


class Collider(Parametric):
    """A collider: the point-plane rules' two @ti.funcs (contact_force, respond; hit for
    emitters' collision rules) and, for drawing and framing, three class methods."""

    kind = "collider"

    @classmethod
    def floor_height(cls, params) -> float | None:
        """Height [m] to draw a floor at, if this collider is a horizontal floor; else None."""
        return None

    @classmethod
    def surface(cls, params, reach: float) -> tuple[np.ndarray, np.ndarray] | None:
        """A triangle mesh to draw, (vertices (V, 3) [m], triangles (T, 3) indices wound
        counter-clockwise seen from the free side, the only side it is drawn from), or None.
        `reach` [m] is the size of the region the particles occupy (for unbounded surfaces)."""
        return None

    @classmethod
    def extent(cls, params) -> tuple[np.ndarray, np.ndarray] | None:
        """Bounding box (lo (3,), hi (3,)) [m] the auto camera should see, or None (unbounded)."""
        return None

    @ti.func
    def contact_force(self, i, x, v, f, r):
        return f

    @ti.func
    def respond(self, i, x, v, r):
        return x, v

    @ti.func
    def hit(self, i, x, v, r):
        """Whether `respond` will reflect this particle's normal velocity (a collision)."""
        return False


class ContactParams(ParamsModel):
    """The parameters of the point-plane rules, shared by every surface collider."""

    restitution: Real = Field(default=0.5, ge=0.0, le=1.0)
    """k_r: share of normal speed kept after a bounce"""
    friction: Real = Field(default=0.0, ge=0.0)
    """k_f [s/m]: v_T decays as exp(−k_f g t) on a flat floor"""
    epsilon: Real = Field(default=1e-3, gt=0.0)
    """ε: contact threshold for distance [m] and normal speed [m/s]"""


class SurfaceCollider(Collider):
    """The point-plane rules of the module docstring on the surface a subclass describes with
    a @ti.func `nearest(i, x) -> (D, N)`: signed distance D [m] of particle i's point x, unit normal N (3,)."""

    per_world = True

    def __init__(self, params, real, arena):
        super().__init__(params, real, arena)
        self.real = real

    @ti.func
    def contact_force(self, i, x, v, f, r):
        big_d, n = self.nearest(i, x)
        d, eps = big_d - r, self.param("epsilon", i)
        vn = n.dot(v)
        fn = n.dot(f)
        if ti.abs(d) < eps and ti.abs(vn) < eps and fn < 0:
            v_t = v - vn * n
            f += -fn * n - self.param("friction", i) * (-fn) * v_t
        return f

    @ti.func
    def hit(self, i, x, v, r):
        big_d, n = self.nearest(i, x)
        return big_d - r < self.param("epsilon", i) and n.dot(v) < 0

    @ti.func
    def respond(self, i, x, v, r):
        big_d, n = self.nearest(i, x)
        d, eps = big_d - r, self.param("epsilon", i)
        vn = n.dot(v)
        snap = d < 0  # inside: put back on the surface
        if d < eps and vn < 0:
            rebound = -self.param("restitution", i) * vn
            if rebound < eps:  # too slow to bounce: come to rest on the surface
                rebound = 0.0
                snap = True
            v = (v - vn * n) + rebound * n
        if snap:
            x -= d * n
        return x, v


def register_collider(name: str):
    """Class decorator: make `cls`, a Collider subclass, usable as `[[colliders]] type = name`
    (registry.py keeps the table)."""
    return registry.checked(registry.register_collider(name), f'@register_collider("{name}")', Collider,
                            "a collider: derive it from Collider or SurfaceCollider")
