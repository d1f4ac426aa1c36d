"""Point-plane collisions (Witkin & Baraff), plane through `point` with unit normal N.

With d = N·(x − p) the signed distance and v_N = (N·v) N, v_T = v − v_N:

- collision when d < ε and N·v < 0: response v' = −k_r v_N + v_T, and a
  particle below the plane is put back on it (x −= d N). A rebound slower
  than ε is zeroed and the particle placed on the surface, so a ball comes
  to rest on the floor instead of bouncing forever or hovering within ε.
- contact when |d| < ε, |N·v| < ε and N·f < 0: the plane pushes back with
  f_c = −(N·f) N and friction f_f = −k_f (−N·f) v_T.
"""

import math

import taichi as ti
from pydantic import Field, field_validator

from ..params import ParamsModel
from ..types import Real, Vec3
from .base import Collider, register_collider


@register_collider("plane")
class Plane(Collider):
    class Params(ParamsModel):
        point: Vec3 = (0.0, 0.0, 0.0)
        """a point on the plane [m]"""
        normal: Vec3 = (0.0, 1.0, 0.0)
        """normal pointing to the free side (normalised on load)"""
        restitution: Real = Field(default=0.5, ge=0.0, le=1.0)
        """k_r: share of normal speed kept after a bounce"""
        friction: Real = Field(default=0.0, ge=0.0)
        """k_f [s/m]: v_T decays as exp(−k_f g t) on a flat floor"""
        epsilon: Real = Field(default=1e-3, gt=0.0)
        """ε: contact threshold for distance [m] and normal speed [m/s]"""

        @field_validator("normal")
        @classmethod
        def _unit(cls, n):
            length = math.sqrt(sum(c * c for c in n))
            if length < 1e-12:
                raise ValueError("must not be the zero vector")
            return tuple(c / length for c in n)

    @classmethod
    def floor_height(cls, params) -> float | None:
        """The plane's height [m] when its normal points up (drawn as a floor)."""
        return float(params.point[1]) if params.normal[1] > 0.999 else None

    @ti.func
    def contact_force(self, x, v, f):
        n, eps = self.normal[None], self.epsilon[None]
        d = n.dot(x - self.point[None])
        vn = n.dot(v)
        fn = n.dot(f)
        if ti.abs(d) < eps and ti.abs(vn) < eps and fn < 0:
            v_t = v - vn * n
            f += -fn * n - self.friction[None] * (-fn) * v_t
        return f

    @ti.func
    def respond(self, x, v):
        n, eps = self.normal[None], self.epsilon[None]
        d = n.dot(x - self.point[None])
        vn = n.dot(v)
        if d < eps and vn < 0:
            rebound = -self.restitution[None] * vn
            if rebound < eps:  # too slow to bounce: come to rest on the surface
                rebound = 0.0
            v = (v - vn * n) + rebound * n
            if d < 0 or rebound == 0:
                x -= d * n
        return x, v
