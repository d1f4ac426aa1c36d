import taichi as ti

from .base import StagedIntegrator, register_integrator


@register_integrator("symplectic_euler")
class SymplecticEuler(StagedIntegrator):
    """Semi-implicit Euler: v(t+h) = v + h a(t), then x(t+h) = x + h v(t+h).
    First order, symplectic: energy error stays bounded."""

    order, stages = 1, 1

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, dt):
        v_new = v + dt * dv
        return x + dt * v_new, v_new
