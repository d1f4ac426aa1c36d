"""Reference solution of docs/assignments/integrator (kept out of the starter file)."""
import taichi as ti

from taichi_particles import StagedIntegrator, register_integrator


@register_integrator("leapfrog")
class Leapfrog(StagedIntegrator):
    """Leapfrog, kick–drift–kick:

        v½ = v + ½ h a(x),    x' = x + h v½,    v' = v½ + ½ h a(x').

    Two force evaluations per step (stage 0 at x, stage 1 at x'); second order, symplectic."""

    order, stages = 2, 2
    symplectic = True

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, h):
        if ti.static(k == 0):  # dv = a(x): kick, then drift
            v = v + 0.5 * h * dv
            x = x + h * v
        else:  # dv = a(x'), v = v½: the second kick
            v = v + 0.5 * h * dv
        return x, v
