"""Box collider: an oriented solid box, centre c, half extents h, turned by `angle`
degrees about the unit `axis` (right-handed). Rotations use Rodrigues' formula

    R(k, θ) v = v cos θ + (k × v) sin θ + k (k·v)(1 − cos θ).

In box coordinates p = R(k, −θ)(x − c), q = |p| − h (per component):

    outside (max q > 0):  D = |p − clamp(p, −h, h)|,  N = R(k, θ) (p − clamp(p, −h, h)) / D
                          (the closest point's face normal on a face; on an edge or a
                          corner, the direction from the closest point)
    inside  (max q ≤ 0):  D = max q < 0 at the nearest face, axis a = argmax q,
                          N = R(k, θ) sign(p_a) e_a: pushed out through that face

and the point-plane rules of base.py with d = D − r (r the particle's radius):
collision when d < ε and N·v < 0, v' = −k_r v_N + v_T, penetration put back
(x −= d N); contact when |d| < ε, |N·v| < ε and N·f < 0, f_c = −(N·f) N,
f_f = −k_f (−N·f) v_T. Drawn as 12 triangles.
"""
import math

import numpy as np
import taichi as ti
from pydantic import field_validator

from ...types import Real, Vec3
from .base import ContactParams, SurfaceCollider, register_collider
from .plane import unit


@ti.func
def rotate(v, k, cos_t, sin_t):
    """R(k, θ) v by Rodrigues' formula, k a unit axis."""
    return v * cos_t + k.cross(v) * sin_t + k * (k.dot(v) * (1 - cos_t))


def rotation_matrix(axis, degrees: float) -> np.ndarray:
    """R(k, θ) as a (3, 3) matrix: R = cos θ I + sin θ [k]× + (1 − cos θ) k kᵀ."""
    k = np.asarray(axis, np.float64)
    t = math.radians(degrees)
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return math.cos(t) * np.eye(3) + math.sin(t) * cross + (1 - math.cos(t)) * np.outer(k, k)


# the 8 corners (signs) and 12 triangles (two per face, counter-clockwise seen from outside) of a box
CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], np.float64)
FACES = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # −x, +x
                  [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # −y, +y
                  [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.int32)  # −z, +z


@register_collider("box")
class Box(SurfaceCollider):
    class Params(ContactParams):
        center: Vec3 = (0.0, 0.0, 0.0)
        """c [m]"""
        half_extents: Vec3
        """h [m], each > 0: the box spans c ± h before rotating"""
        axis: Vec3 = (0.0, 1.0, 0.0)
        """rotation axis (normalised on load)"""
        angle: Real = 0.0
        """rotation about `axis` [degrees], right-handed"""

        @field_validator("half_extents")
        @classmethod
        def _positive(cls, h):
            if not all(c > 0 for c in h):
                raise ValueError(f"each half extent must be > 0 [m], got {list(h)}")
            return h

        @field_validator("axis")
        @classmethod
        def _unit(cls, k):
            return unit(k, "must not be the zero vector (the rotation axis)")

    def prepare(self, name: str, value):
        """`angle` is stored in radians."""
        return math.radians(value) if name == "angle" else value

    @classmethod
    def corners(cls, params) -> np.ndarray:
        """The 8 corners [m], (8, 3), in the order of CORNERS."""
        turn = rotation_matrix(params.axis, params.angle)
        return np.asarray(params.center) + (CORNERS * np.asarray(params.half_extents)) @ turn.T

    @classmethod
    def surface(cls, params, reach: float):
        return cls.corners(params), FACES

    @classmethod
    def extent(cls, params):
        c = cls.corners(params)
        return c.min(axis=0), c.max(axis=0)

    @ti.func
    def nearest(self, i, x):
        h, k, t = self.param("half_extents", i), self.param("axis", i), self.param("angle", i)
        cos_t, sin_t = ti.cos(t), ti.sin(t)
        p = rotate(x - self.param("center", i), k, cos_t, -sin_t)  # into box coordinates
        q = ti.abs(p) - h
        dist = q.max()
        n = ti.Vector.zero(self.real, 3)
        if dist > 0:  # outside: towards the closest point on the surface
            delta = p - ti.math.clamp(p, -h, h)
            dist = delta.norm()
            n = delta / dist
        else:  # inside: through the nearest face
            a, best = 0, q[0]
            for c in ti.static(range(1, 3)):
                if q[c] > best:
                    a, best = c, q[c]
            for c in ti.static(range(3)):
                if c == a:
                    n[c] = 1.0 if p[c] >= 0 else -1.0
        return dist, rotate(n, k, cos_t, sin_t)
