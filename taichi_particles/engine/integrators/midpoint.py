import taichi as ti

from .base import StagedIntegrator, register_integrator


@register_integrator("midpoint")
class Midpoint(StagedIntegrator):
    """Explicit midpoint (RK2): y_mid = y + h/2 ẏ(y), then y(t+h) = y + h ẏ(y_mid)."""

    order, stages = 2, 2
    scratch = ("x0", "v0")

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, dt):
        if ti.static(k == 0):
            self.x0[i], self.v0[i] = x, v
            x, v = x + 0.5 * dt * dx, v + 0.5 * dt * dv
        else:
            x, v = self.x0[i] + dt * dx, self.v0[i] + dt * dv
        return x, v

    @staticmethod
    def one_step(A, y, h):
        """y_mid = y + h/2 A y, y' = y + h A y_mid on the linear test system (stability.py)."""
        mid = y + 0.5 * h[:, None] * (y @ A.T)
        return y + h[:, None] * (mid @ A.T)
