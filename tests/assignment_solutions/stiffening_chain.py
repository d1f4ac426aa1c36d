"""Reference solution of docs/assignments/force (kept out of the starter file)."""
import taichi as ti

from taichi_particles import NaryForce, ParamsModel, register_force


@register_force("stiffening_chain")
@ti.data_oriented
class StiffeningChain(NaryForce):
    """Particle a is linked to a + 1 by a spring that stiffens as it stretches. With
    l = x_a − x_b, L = |l|, d = l/L and stretch s = L − r:

        f_a = −k (s + α s³) d,    f_b = −f_a,    U = k (½ s² + ¼ α s⁴)."""

    conservative = True
    mass_power = 0

    class Params(ParamsModel):
        k: float = 20.0
        """stiffness [N/m]"""
        alpha: float = 5.0
        """cubic coefficient α [1/m²]"""
        rest: float = 0.5
        """rest length r [m]"""

    @ti.func
    def pair_force(self, state, a):
        """f_a [N] of the spring between a and a + 1."""
        l = state.x[a] - state.x[a + 1]
        length = l.norm()
        f = ti.Vector.zero(state.real, 3)
        if length > 0:  # coincident ends: no direction, no force
            s = length - self.rest[None]
            f = -self.k[None] * (s + self.alpha[None] * s**3) * l / length
        return f

    @ti.func
    def accumulate(self, state):
        for a in range(state.n - 1):
            if state.is_alive(a) and state.is_alive(a + 1):
                f = self.pair_force(state, a)
                state.f[a] += f
                state.f[a + 1] -= f

    @ti.func
    def potential(self, state, total: ti.template(), k):
        for a in range(state.n - 1):
            if state.is_alive(a) and state.is_alive(a + 1):
                s = (state.x[a] - state.x[a + 1]).norm() - self.rest[None]
                total[k] += ti.cast(self.k[None] * (0.5 * s**2 + 0.25 * self.alpha[None] * s**4), ti.f64)
