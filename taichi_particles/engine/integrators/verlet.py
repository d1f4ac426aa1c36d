import taichi as ti

from .base import StagedIntegrator, register_integrator


@register_integrator("verlet")
class VelocityVerlet(StagedIntegrator):
    """Velocity Verlet: x(t+h) = x + h v + h²/2 a(t);  v(t+h) = v + h/2 (a(t) + a(t+h)).
    Second order and symplectic for position-only forces. Velocity-dependent
    forces at t+h are evaluated with the predicted velocity v + h a(t)."""

    order, stages = 2, 2
    scratch = ("v0", "a0")

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, dt):
        if ti.static(k == 0):
            self.v0[i], self.a0[i] = v, dv
            x, v = x + dt * dx + 0.5 * dt * dt * dv, v + dt * dv
        else:
            v = self.v0[i] + 0.5 * dt * (self.a0[i] + dv)
        return x, v
