import taichi as ti

from .base import StagedIntegrator, register_integrator


@register_integrator("explicit_euler")
class ExplicitEuler(StagedIntegrator):
    """Forward Euler: y(t+h) = y(t) + h ẏ(t). First order; gains energy on oscillators."""

    order, stages = 1, 1

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, dt):
        return x + dt * dx, v + dt * dv
