"""Unary forces: each particle feels them from its own state alone."""

import taichi as ti
from pydantic import Field

from ...types import Real, Vec3
from .base import ParamsModel, UnaryForce, register_force


@register_force("gravity")
class Gravity(UnaryForce):
    """Uniform gravity f = m g, potential U = −m g·x."""

    conservative = True
    position_only = True
    per_world = True

    class Params(ParamsModel):
        g: Vec3 = (0.0, -9.81, 0.0)
        """gravitational acceleration [m/s²]"""

    @ti.func
    def force(self, i, x, v, m):
        return m * self.param("g", i)

    @ti.func
    def potential(self, i, x, v, m):
        """U = −m g·x [J] (m g h for g = (0, −g, 0) at height h)."""
        return -m * self.param("g", i).dot(x)


@register_force("drag")
class Drag(UnaryForce):
    """Viscous drag f = −k_d (v − u_air): drag in a wind of velocity u_air (still air by
    default, f = −k_d v); a particle under drag alone tends to u_air. ∂f/∂v = −k_d I either way."""

    per_world = True

    class Params(ParamsModel):
        kd: Real = Field(default=0.1, ge=0)
        """drag coefficient [N·s/m], ≥ 0 (a negative one would pump energy in)"""
        air_velocity: Vec3 = (0.0, 0.0, 0.0)
        """u_air: velocity of the air [m/s]"""

    @classmethod
    def damping_rate(cls, params) -> float:
        return params.kd

    @ti.func
    def force(self, i, x, v, m):
        return -self.param("kd", i) * (v - self.param("air_velocity", i))

    @ti.func
    def damping(self, i, m):
        return self.param("kd", i)


@register_force("wind")
class Wind(UnaryForce):
    """Constant wind f = k v_wind (course notes' form; pair with drag for a terminal velocity)."""

    per_world = True

    class Params(ParamsModel):
        k: Real = Field(default=0.1, ge=0)
        """coupling [N·s/m], ≥ 0 (reverse the wind with velocity, not k)"""
        velocity: Vec3 = (1.0, 0.0, 0.0)
        """wind velocity [m/s]"""

    @ti.func
    def force(self, i, x, v, m):
        return self.param("k", i) * self.param("velocity", i)
