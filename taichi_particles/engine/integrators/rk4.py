import taichi as ti

from .base import StagedIntegrator, register_integrator


@register_integrator("rk4")
class RK4(StagedIntegrator):
    """Classical Runge-Kutta: k1 = ẏ(y), k2 = ẏ(y + h/2 k1), k3 = ẏ(y + h/2 k2),
    k4 = ẏ(y + h k3);  y(t+h) = y + h/6 (k1 + 2 k2 + 2 k3 + k4)."""

    order, stages = 4, 4
    scratch = ("x0", "v0", "kx", "kv")  # start of step; running sum of weighted k's

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, dt):
        if ti.static(k == 0):
            self.x0[i], self.v0[i] = x, v
            self.kx[i], self.kv[i] = dx, dv
        elif ti.static(k < 3):
            self.kx[i] += 2 * dx
            self.kv[i] += 2 * dv
        if ti.static(k < 2):  # next evaluation at y + h/2 k
            x, v = self.x0[i] + 0.5 * dt * dx, self.v0[i] + 0.5 * dt * dv
        elif ti.static(k == 2):  # next evaluation at y + h k3
            x, v = self.x0[i] + dt * dx, self.v0[i] + dt * dv
        else:
            x, v = self.x0[i] + dt / 6 * (self.kx[i] + dx), self.v0[i] + dt / 6 * (self.kv[i] + dv)
        return x, v

    @staticmethod
    def one_step(A, y, h):
        """The four stages above on the linear test system (stability.py)."""
        hh = h[:, None]
        k1 = y @ A.T
        k2 = (y + 0.5 * hh * k1) @ A.T
        k3 = (y + 0.5 * hh * k2) @ A.T
        k4 = (y + hh * k3) @ A.T
        return y + hh / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
