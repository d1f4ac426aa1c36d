"""Implicit (backward) Euler after Baraff & Witkin, *Large Steps in Cloth Simulation* (1998).

One Newton step per time step on v(t+h) = v + h M⁻¹ f(x + h v(t+h), v(t+h)):

    (M − h ∂f/∂v − h² ∂f/∂x) Δv = h (f0 + h ∂f/∂x v0),    v1 = v0 + Δv,    x1 = x0 + h v1

with f0 the force at the start of the step. ∂f/∂x and ∂f/∂v come from each
n-ary force's `apply_jacobian` (springs); unary forces and contact forces
enter f0 only (explicitly). The system is solved by conjugate gradients,
matrix-free (no matrix is ever assembled), with a Jacobi preconditioner
(M − h·diag ∂f/∂v − h²·diag ∂f/∂x). Pinned particles (inverse mass 0) and dead
slots are constraints: their Δv is held at 0 by zeroing their residual and
search direction (Baraff & Witkin's filter).

Each CG iteration is one kernel launch (three parallel loops and two
reductions); Python reads the residual between launches to stop at
`[simulation] cg_tolerance` (relative, preconditioned norm) or
`cg_max_iterations`. For linear springs (zero rest length) one Newton step is
exact, so the step equals the one-step map in stability.ONE_STEP.
"""
import taichi as ti

from .base import Integrator, register_integrator


@register_integrator("implicit_euler")
class ImplicitEuler(Integrator):
    order, stages = 1, 1
    fused = False
    scratch = ("f0", "dv", "r", "z", "p", "q", "diag")

    def __init__(self, state, arena):
        super().__init__(state, arena)
        self.rz = arena.scalar(state.real)  # r·z of the current iteration
        self.rz_start = arena.scalar(state.real)
        self.pq = arena.scalar(state.real)
        self.alpha = arena.scalar(state.real)
        self.tolerance, self.max_iterations = 1e-6, 200
        """CG stopping rule (set from [simulation] cg_tolerance, cg_max_iterations)"""
        self.solves, self.iterations, self.most_iterations = 0, 0, 0
        """steps solved, CG iterations in all, and the most any step took"""

    @ti.func
    def free(self, state, i):
        """Whether particle i takes part in the solve (alive and not pinned)."""
        return state.is_alive(i) and state.get("inv_mass", i) > 0

    @ti.kernel
    def setup(self, system: ti.template(), h_arg: ti.f64):
        s, h = system.state, system.step_length(h_arg)
        system.accumulate_forces()
        for i in range(s.n):
            self.f0[i] = system.total_force(i, s.x[i], s.v[i])
            system.clear_force(i)
            self.q[i] = ti.Vector.zero(s.real, 3)
            self.diag[i] = ti.Vector.one(s.real, 3) * s.get("mass", i)
        for force in ti.static(self.linear):
            force.apply_jacobian(s, s.v, self.q, 1.0, 0.0)  # q = ∂f/∂x v0
        for force in ti.static(self.diagonal):
            force.jacobian_diagonal(s, self.diag, -h * h, -h)
        self.rz[None] = 0
        for i in range(s.n):
            r = ti.Vector.zero(s.real, 3)
            if self.free(s, i):
                r = h * (self.f0[i] + h * self.q[i])
            self.r[i], self.dv[i] = r, ti.Vector.zero(s.real, 3)
            z = r / self.diag[i] if self.free(s, i) else r
            self.z[i], self.p[i] = z, z
            self.rz[None] += r.dot(z)
        self.rz_start[None] = self.rz[None]

    @ti.kernel
    def iterate(self, system: ti.template(), h_arg: ti.f64):
        """One CG iteration: q = A p; α = r·z / p·q; Δv += α p; r −= α q; z = P⁻¹ r; p = z + β p."""
        s, h = system.state, system.step_length(h_arg)
        for i in range(s.n):
            self.q[i] = s.get("mass", i) * self.p[i]
        for force in ti.static(self.linear):
            force.apply_jacobian(s, self.p, self.q, -h * h, -h)
        self.pq[None] = 0
        for i in range(s.n):
            if self.free(s, i):
                self.pq[None] += self.p[i].dot(self.q[i])
            else:
                self.q[i] = ti.Vector.zero(s.real, 3)
        self.alpha[None] = self.rz[None] / self.pq[None]
        rz_old = self.rz[None]
        self.rz[None] = 0
        for i in range(s.n):
            alpha = self.alpha[None]
            self.dv[i] += alpha * self.p[i]
            r = self.r[i] - alpha * self.q[i]
            z = r / self.diag[i] if self.free(s, i) else r
            self.r[i], self.z[i] = r, z
            self.rz[None] += r.dot(z)
        beta = self.rz[None] / rz_old
        for i in range(s.n):
            self.p[i] = self.z[i] + beta * self.p[i]

    @ti.kernel
    def update(self, system: ti.template(), step: ti.i64, h_arg: ti.f64, check: ti.template()):
        s, h = system.state, system.step_length(h_arg)
        for i in range(s.n):
            if s.is_alive(i):
                v = s.v[i] + self.dv[i]
                x = s.x[i] + h * v
                s.x[i], s.v[i] = system.after_step(i, x, v, h, step, check)

    def step(self, system, step, h, check):
        if not hasattr(self, "linear"):  # the n-ary forces that give a Jacobian (the rest stay explicit)
            self.linear = [f for f in system.model.nary if f.apply_jacobian is not None]
            self.diagonal = [f for f in system.model.nary if f.jacobian_diagonal is not None]
        self.setup(system, h)
        start, done = self.rz_start[None], 0
        while done < self.max_iterations and start > 0 and self.rz[None] > self.tolerance**2 * start:
            self.iterate(system, h)
            done += 1
        self.solves, self.iterations = self.solves + 1, self.iterations + done
        self.most_iterations = max(self.most_iterations, done)
        self.update(system, step, h, check)
