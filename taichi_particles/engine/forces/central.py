"""Central forces: a fixed attractor at a point.

**central_gravity** (Newton, the Kepler problem): with r = x − center, r = |r|, r̂ = r/r,

    f = −GM m r̂ / r² = −GM m r / r³        [N]
    U = −GM m / r                          [J]    (f = −∇U)

GM [m³/s²] is the attractor's gravitational parameter (the Sun's: 1.327e20). The
attractor itself is not a particle and does not move. At r = 0 the force and the
potential are singular; there both are returned as 0 (a particle placed exactly on
the centre, e.g. a pinned particle drawn as the Sun, feels nothing and gives no NaN).
"""
import taichi as ti
from pydantic import Field

from ...types import Real, Vec3
from .base import ParamsModel, UnaryForce, register_force


@register_force("central_gravity")
class CentralGravity(UnaryForce):
    """Attraction to a fixed centre, f = −GM m r̂/r², potential U = −GM m/r."""

    conservative = True
    position_only = True

    class Params(ParamsModel):
        gm: Real = Field(default=1.0, ge=0)
        """GM: gravitational parameter of the attractor [m³/s²], ≥ 0"""
        center: Vec3 = (0.0, 0.0, 0.0)
        """position of the attractor [m]"""

    @ti.func
    def force(self, i, x, v, m):
        r = x - self.center[None]
        r2 = r.dot(r)
        f = ti.zero(r)
        if r2 > 0:
            f = -self.gm[None] * m * r / (r2 * ti.sqrt(r2))  # f = −GM m r / r³
        return f

    @ti.func
    def potential(self, i, x, v, m):
        """U = −GM m / r [J] (0 at r = 0)."""
        r = (x - self.center[None]).norm()
        u = 0.0 * m  # of the particle's precision
        if r > 0:
            u = -self.gm[None] * m / r
        return u


@register_force("harmonic_trap")
class HarmonicTrap(UnaryForce):
    """A harmonic trap (a Paul or Penning trap's time-averaged pull, optical tweezers):
    f = −m ω² (x − c), U = ½ m ω² |x − c|²; every particle oscillates at ω [rad/s]."""

    conservative = True
    position_only = True

    class Params(ParamsModel):
        omega: Real = Field(default=1.0, gt=0)
        """ω: the trap's angular frequency [rad/s], > 0"""
        center: Vec3 = (0.0, 0.0, 0.0)
        """the trap's centre [m]"""

    @ti.func
    def force(self, i, x, v, m):
        return -m * self.omega[None] * self.omega[None] * (x - self.center[None])

    @ti.func
    def potential(self, i, x, v, m):
        r = x - self.center[None]
        return 0.5 * m * self.omega[None] * self.omega[None] * r.dot(r)
