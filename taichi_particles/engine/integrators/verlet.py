import numpy as np
import taichi as ti

from .base import StagedIntegrator, register_integrator


@register_integrator("verlet")
class VelocityVerlet(StagedIntegrator):
    """Velocity Verlet: x(t+h) = x + h v + h²/2 a(t);  v(t+h) = v + h/2 (a(t) + a(t+h)).
    Second order and symplectic for position-only forces. Velocity-dependent
    forces at t+h are evaluated with the predicted velocity v + h a(t)."""

    order, stages = 2, 2
    symplectic = True
    scratch = ("v0", "a0")

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, dt):
        if ti.static(k == 0):
            self.v0[i], self.a0[i] = v, dv
            x, v = x + dt * dx + 0.5 * dt * dt * dv, v + dt * dv
        else:
            v = self.v0[i] + 0.5 * dt * (self.a0[i] + dv)
        return x, v

    @staticmethod
    def one_step(A, y, h):
        """The stages above on the linear test system (stability.py): a(t+h) is evaluated with
        the predicted velocity v + h a(t), as the engine does."""
        x, v = y[:, 0], y[:, 1]
        a0 = A[1, 0] * x + A[1, 1] * v
        x1 = x + h * v + 0.5 * h * h * a0
        a1 = A[1, 0] * x1 + A[1, 1] * (v + h * a0)
        return np.stack([x1, v + 0.5 * h * (a0 + a1)], axis=1)
