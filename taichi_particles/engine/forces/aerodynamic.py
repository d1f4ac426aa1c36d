"""Air pressure on cloth and soft-body triangles: what makes a flag flap and a curtain billow.

For a triangle with corners a, b, c, velocities v_a, v_b, v_c and area vector
A n̂ = ½ (b − a) × (c − a), in a wind of velocity w, the relative air velocity
is u = w − (v_a + v_b + v_c)/3 and the pressure force, normal to the triangle, is

    f_t = ½ ρ C_d A (u·n̂) |u·n̂| n̂,

shared equally by the three corners (each gets f_t / 3). A triangle edge-on to
the air feels nothing; one square to it feels the full ½ ρ C_d A |u|².
Particles gather the forces of their own triangles (a CSR list, no atomics).
The force has no Jacobian here: implicit Euler treats it explicitly.
"""
import numpy as np
import taichi as ti
from pydantic import Field

from ...errors import SceneError
from ...types import Real, Vec3
from ..parts import PartSpec
from .base import NaryForce, ParamsModel, grouped, register_force


@register_force("aerodynamic")
@ti.data_oriented
class Aerodynamic(NaryForce):
    class Params(ParamsModel):
        velocity: Vec3 = (1.0, 0.0, 0.0)
        """w: wind velocity [m/s]"""
        density: Real = Field(default=1.2, ge=0)
        """ρ: air density [kg/m³]"""
        drag: Real = Field(default=1.0, ge=0)
        """C_d: pressure drag coefficient of a flat plate (about 1 to 2)"""

    @classmethod
    def spec_for(cls, params, model, where: tuple) -> PartSpec:
        """The entry's spec with the scene's mesh triangles (a SceneError if it has none)."""
        surfaces = model.surfaces
        if surfaces is None or not len(surfaces[0]):
            raise SceneError(where, "aerodynamic acts on the triangles of a [[cloth]] or [[soft_body]]; "
                                    "the scene has none (for particles use drag and wind)")
        return PartSpec(cls, params, {"triangles": surfaces[0], "n": model.n}, where)

    @classmethod
    def make(cls, spec: PartSpec, making) -> "Aerodynamic":
        return cls(spec.params, making.real, making.arena, spec.data["triangles"], spec.data["n"])

    def __init__(self, params, real, arena, triangles: np.ndarray, n: int):
        """triangles (T, 3) global slots, counter-clockwise about the front; n particle slots."""
        super().__init__(params, real, arena)
        self.triangles, self.n = triangles, n
        self.corners = arena.vector(3, ti.i32, len(triangles))
        self.offsets = arena.scalar(ti.i32, n + 1)
        self.incident = arena.scalar(ti.i32, 3 * len(triangles))

    def upload(self) -> None:
        super().upload()
        t = self.triangles
        self.corners.from_numpy(t.astype(np.int32))
        order, offsets = grouped(t.ravel(), self.n)  # each particle's triangle corners
        self.offsets.from_numpy(offsets.astype(np.int32))
        self.incident.from_numpy((order // 3).astype(np.int32))

    @ti.func
    def triangle_force(self, state, t):
        """f_t [N] on triangle t (zero if a corner is dead)."""
        a, b, c = self.corners[t][0], self.corners[t][1], self.corners[t][2]
        f = ti.Vector.zero(state.real, 3)
        if state.is_alive(a) and state.is_alive(b) and state.is_alive(c):
            x, v = ti.static(state.x, state.v)
            area_normal = 0.5 * (x[b] - x[a]).cross(x[c] - x[a])  # A n̂
            area = area_normal.norm()
            if area > 0:
                n = area_normal / area
                u = self.velocity[None] - (v[a] + v[b] + v[c]) / 3
                un = u.dot(n)
                f = 0.5 * self.density[None] * self.drag[None] * area * un * ti.abs(un) * n
        return f

    @ti.func
    def accumulate(self, state):
        for i in range(state.n):
            if state.is_alive(i):
                f = ti.Vector.zero(state.real, 3)
                for e in range(self.offsets[i], self.offsets[i + 1]):
                    f += self.triangle_force(state, self.incident[e]) / 3
                state.f[i] += f
