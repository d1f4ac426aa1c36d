"""Assignment 2: a planet's gravity. Fill in the two parts marked TODO.

A planet of mass M at c pulls each particle of mass m: with r = x − c,

    f = −G M m r / |r|³,    U = −G M m / |r|.

Check it: taichi-particles grade docs/assignments/planet/my_gravity.py
"""
import taichi as ti

from taichi_particles import ParamsModel, UnaryForce, Vec3, register_force


@register_force("planet_gravity")
class PlanetGravity(UnaryForce):
    conservative = True  # we give a potential: the checker compares f with −∇U
    mass_power = 1  # f is proportional to the particle's mass

    class Params(ParamsModel):
        gm: float = 1.0
        """G M [m³/s²]"""
        center: Vec3 = (0.0, 0.0, 0.0)
        """c: the planet's centre [m]"""

    @ti.func
    def force(self, i, x, v, m):
        """The force [N] on particle i (mass m [kg]) at x [m]: a 3-vector."""
        r = x - self.center[None]
        # TODO 1: return f = −G M m r / |r|³ (self.gm[None] is G M)
        return 0 * r

    @ti.func
    def potential(self, i, x, v, m):
        """U [J] of particle i."""
        r = x - self.center[None]
        # TODO 2: return U = −G M m / |r|
        return 0.0
