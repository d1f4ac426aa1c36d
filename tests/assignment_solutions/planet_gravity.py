"""Reference solution of docs/assignments/planet (kept out of the starter file)."""
import taichi as ti

from taichi_particles import ParamsModel, UnaryForce, Vec3, register_force


@register_force("planet_gravity")
class PlanetGravity(UnaryForce):
    """A planet of mass M at c pulls each particle: with r = x − c,

        f = −G M m r / |r|³,    U = −G M m / |r|."""

    conservative = True
    mass_power = 1

    class Params(ParamsModel):
        gm: float = 1.0
        """G M [m³/s²]"""
        center: Vec3 = (0.0, 0.0, 0.0)
        """c: the planet's centre [m]"""

    @ti.func
    def force(self, i, x, v, m):
        r = x - self.center[None]
        r2 = r.dot(r)
        return -self.gm[None] * m * r / (r2 * ti.sqrt(r2))

    @ti.func
    def potential(self, i, x, v, m):
        r = x - self.center[None]
        return -self.gm[None] * m / ti.sqrt(r.dot(r))
