"""Assignment 1: a stiffening spring chain. Fill in the three parts marked TODO.

Particle a is linked to a + 1 by a spring that stiffens as it stretches. With
l = x_a − x_b, L = |l|, d = l/L and stretch s = L − r:

    f_a = −k (s + α s³) d,    f_b = −f_a,    U = k (½ s² + ¼ α s⁴).

Check it: taichi-particles grade docs/assignments/force/my_force.py
"""
import taichi as ti

from taichi_particles import NaryForce, ParamsModel, register_force


@register_force("stiffening_chain")
@ti.data_oriented
class StiffeningChain(NaryForce):
    conservative = True  # we give a potential: the checker compares f with −∇U
    mass_power = 0  # f does not depend on the particles' masses

    class Params(ParamsModel):
        k: float = 20.0
        """stiffness [N/m]"""
        alpha: float = 5.0
        """cubic coefficient α [1/m²]"""
        rest: float = 0.5
        """rest length r [m]"""

    @ti.func
    def pair_force(self, state, a):
        """f_a [N] of the spring between a and a + 1 (read self.k[None], self.alpha[None], self.rest[None])."""
        l = state.x[a] - state.x[a + 1]
        f = ti.Vector.zero(state.real, 3)
        # TODO 1: f = −k (s + α s³) d. What if the two ends are at the same point?
        return f

    @ti.func
    def accumulate(self, state):
        for a in range(state.n - 1):
            if state.is_alive(a) and state.is_alive(a + 1):
                f = self.pair_force(state, a)
                # TODO 2: add the force into both ends' accumulators, state.f[a] and state.f[a + 1]

    @ti.func
    def potential(self, state, total: ti.template(), k):
        for a in range(state.n - 1):
            if state.is_alive(a) and state.is_alive(a + 1):
                s = (state.x[a] - state.x[a + 1]).norm() - self.rest[None]
                # TODO 3: total[k] += U of this spring [J], as ti.cast(..., ti.f64)
