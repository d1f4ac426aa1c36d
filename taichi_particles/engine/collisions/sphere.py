"""Sphere collider: centre c, radius R; solid, or a container with `inside = true`.

With s = +1 (solid: particles stay outside) or −1 (inside: particles stay in):

    D = s (|x − c| − R)            signed distance of the centre [m], > 0 on the free side
    N = s (x − c) / |x − c|        unit normal at the closest point, towards the free side

and the point-plane rules of base.py with d = D − r (r the particle's radius):
collision when d < ε and N·v < 0, v' = −k_r v_N + v_T, penetration put back
(x −= d N, along the radius); contact when |d| < ε, |N·v| < ε and N·f < 0,
f_c = −(N·f) N, f_f = −k_f (−N·f) v_T. A particle at the centre takes N = s·ŷ.
Drawn as an icosphere (subdivided icosahedron, 642 vertices), seen from the free
side only: a container shows its far wall, never hides what is inside.
"""
import numpy as np
import taichi as ti
from pydantic import Field

from ...types import Real, Vec3
from .base import ContactParams, SurfaceCollider, register_collider

SUBDIVISIONS = 3
"""icosphere refinement for drawing: 20·4³ = 1280 triangles"""


def icosphere(subdivisions: int = SUBDIVISIONS) -> tuple[np.ndarray, np.ndarray]:
    """A unit sphere: vertices (V, 3) on |v| = 1 and outward-wound triangles (T, 3)."""
    t = (1.0 + 5.0**0.5) / 2.0
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
         (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
             (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
             (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    vertices = [np.array(p, np.float64) / np.linalg.norm(p) for p in v]
    for _ in range(subdivisions):
        midpoint, refined = {}, []

        def middle(a, b):
            key = (min(a, b), max(a, b))
            if key not in midpoint:
                m = vertices[a] + vertices[b]
                vertices.append(m / np.linalg.norm(m))
                midpoint[key] = len(vertices) - 1
            return midpoint[key]

        for a, b, c in faces:
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            refined += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = refined
    return np.array(vertices), np.array(faces, np.int32)


@register_collider("sphere")
class Sphere(SurfaceCollider):
    class Params(ContactParams):
        center: Vec3 = (0.0, 0.0, 0.0)
        """c [m]"""
        radius: Real = Field(gt=0.0)
        """R [m]"""
        inside: bool = Field(default=False, strict=True)
        """true: a hollow container, particles are kept inside"""

    def prepare(self, name: str, value):
        """`inside` is stored as the side s = −1 (inside) or +1 (outside)."""
        return (-1.0 if value else 1.0) if name == "inside" else value

    @classmethod
    def surface(cls, params, reach: float):
        """The icosphere, wound to face the free side: outwards, or inwards for a container."""
        vertices, triangles = icosphere()
        return np.asarray(params.center) + params.radius * vertices, triangles[:, ::-1] if params.inside else triangles

    @classmethod
    def extent(cls, params):
        c, r = np.asarray(params.center, np.float64), params.radius
        return c - r, c + r

    @ti.func
    def nearest(self, i, x):
        side = self.param("inside", i)  # s
        delta = x - self.param("center", i)
        dist = delta.norm()
        n = ti.Vector([0.0, 1.0, 0.0], dt=self.real)
        if dist > 0:
            n = delta / dist
        return side * (dist - self.param("radius", i)), side * n
