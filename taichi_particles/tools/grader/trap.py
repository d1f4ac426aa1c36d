"""The checker's oscillator force: a harmonic trap, each particle pulled towards one point.

With d = x − c:

    f = −k d            [N]
    U = ½ k |d|²        [J]    (f = −∇U)

A unary force, so explicit (staged) integrators evaluate it inside their fused particle loop,
where a zero-rest-length spring to a pinned anchor (the same ODE, ẍ = −(k/m) d) would add an
n-ary pass per stage; with mass m_j = k/ω_j² per particle, one trap holds oscillators of any
frequencies (bank.py). Registered as `checker_trap` (the checker checks it like every force).
"""
import taichi as ti
from pydantic import Field

from ...engine.forces import ParamsModel, UnaryForce, register_force
from ...types import Real, Vec3


@register_force("checker_trap")
class HarmonicTrap(UnaryForce):
    """Pull towards a point, f = −k (x − c), potential U = ½ k |x − c|²."""

    conservative = True
    mass_power = 0

    class Params(ParamsModel):
        k: Real = Field(default=1.0, ge=0)
        """stiffness [N/m], ≥ 0"""
        center: Vec3 = (0.0, 0.0, 0.0)
        """c: the trap's centre [m]"""

    @ti.func
    def force(self, i, x, v, m):
        return -self.k[None] * (x - self.center[None])  # f = −k (x − c)

    @ti.func
    def potential(self, i, x, v, m):
        d = x - self.center[None]
        return 0.5 * self.k[None] * d.dot(d)  # U = ½ k |x − c|²
