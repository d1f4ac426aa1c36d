import taichi as ti

from .base import StagedIntegrator, register_integrator


@register_integrator("explicit_euler")
class ExplicitEuler(StagedIntegrator):
    """Forward Euler: y(t+h) = y(t) + h ẏ(t). First order; gains energy on oscillators."""

    order, stages = 1, 1

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, dt):
        return x + dt * dx, v + dt * dv

    @staticmethod
    def one_step(A, y, h):
        """y' = y + h A y on the linear test system (stability.py)."""
        return y + h[:, None] * (y @ A.T)
