import numpy as np
import taichi as ti

from .base import StagedIntegrator, register_integrator


@register_integrator("symplectic_euler")
class SymplecticEuler(StagedIntegrator):
    """Semi-implicit Euler: v(t+h) = v + h a(t), then x(t+h) = x + h v(t+h).
    First order, symplectic: energy error stays bounded."""

    order, stages = 1, 1
    symplectic = True

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, dt):
        v_new = v + dt * dv
        return x + dt * v_new, v_new

    @staticmethod
    def one_step(A, y, h):
        """v' = v + h a(x, v), then x' = x + h v' on the linear test system (stability.py)."""
        x, v = y[:, 0], y[:, 1]
        v1 = v + h * (A[1, 0] * x + A[1, 1] * v)
        return np.stack([x + h * v1, v1], axis=1)
