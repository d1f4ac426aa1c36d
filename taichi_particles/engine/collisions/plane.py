"""Point-plane collisions (Witkin & Baraff), plane through `point` with unit normal N.

    D = N·(x − p)                                  signed distance of the centre [m]

and the rules of base.py with d = D − r (r the particle's radius): collision
when d < ε and N·v < 0, v' = −k_r v_N + v_T; contact when |d| < ε, |N·v| < ε
and N·f < 0, f_c = −(N·f) N, f_f = −k_f (−N·f) v_T. A ball at rest sits with
its centre r above the plane.

Drawn as the checkered ground when horizontal (N = +y); otherwise as a square
of side 4·reach centred on `point`, seen from the free side only (a wall never
hides the particles in front of it).
"""

import math

import numpy as np
import taichi as ti
from pydantic import field_validator

from ...types import Vec3
from .base import ContactParams, SurfaceCollider, register_collider


def unit(n, what: str = "must not be the zero vector"):
    """n / |n| as a tuple (a unit vector is kept as it is, so normalising twice changes
    nothing); ValueError for the zero vector."""
    length = math.sqrt(sum(c * c for c in n))
    if length < 1e-12:
        raise ValueError(what)
    if abs(length - 1.0) < 4e-16:
        return tuple(float(c) for c in n)
    return tuple(c / length for c in n)


def tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) that make (t1, t2, n) a right-handed orthonormal basis."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(helper, n)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


@register_collider("plane")
class Plane(SurfaceCollider):
    class Params(ContactParams):
        point: Vec3 = (0.0, 0.0, 0.0)
        """a point on the plane [m]"""
        normal: Vec3 = (0.0, 1.0, 0.0)
        """normal pointing to the free side (normalised on load)"""

        @field_validator("normal")
        @classmethod
        def _unit(cls, n):
            return unit(n)

    @classmethod
    def floor_height(cls, params) -> float | None:
        """The plane's height [m] when its normal points up (drawn as a floor)."""
        return float(params.point[1]) if params.normal[1] > 0.999 else None

    @classmethod
    def surface(cls, params, reach: float):
        """A square (4 vertices, 2 triangles) of side 4·reach [m] in the plane, centred on
        `point`; None for a horizontal floor (the renderers draw it as the ground)."""
        if cls.floor_height(params) is not None:
            return None
        n = np.asarray(params.normal, np.float64)
        t1, t2 = tangents(n)
        half = 2.0 * reach
        corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
        vertices = np.array([np.asarray(params.point) + half * (a * t1 + b * t2) for a, b in corners])
        return vertices, np.array([[0, 1, 2], [0, 2, 3]], np.int32)

    @ti.func
    def nearest(self, i, x):
        n = self.param("normal", i)
        return n.dot(x - self.param("point", i)), n
