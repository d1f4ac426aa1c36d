"""Implicit (backward) Euler after Baraff & Witkin, *Large Steps in Cloth Simulation* (1998).

One Newton step per time step on v(t+h) = v + h M⁻¹ f(x + h v(t+h), v(t+h)):

    (M − h ∂f/∂v − h² ∂f/∂x) Δv = h (f0 + h ∂f/∂x v0),    v1 = v0 + Δv,    x1 = x0 + h v1

with f0 the force at the start of the step. ∂f/∂x and ∂f/∂v come from each
n-ary force's `apply_jacobian` (springs) and from each unary force's `damping`
(drag: ∂f/∂v = −k_d I, so drag is implicit too and limits no step); the other
unary forces and the contact forces enter f0 only (explicitly). The system is solved by conjugate gradients,
matrix-free (no matrix is ever assembled), with a Jacobi preconditioner
(M − h·diag ∂f/∂v − h²·diag ∂f/∂x). Pinned particles (inverse mass 0) and dead
slots are constraints: their Δv is held at 0 by zeroing their residual and
search direction (Baraff & Witkin's filter); the loops stop at the system's
`live_end` (every slot from there on is dead: the unused top of the last
emitter's pool).

Small scenes (the serial path) run the whole step, CG loop included, inside
the system's serial kernel, many steps per launch. Large ones (`launch`, the
parallel path) run each CG iteration as one kernel launch (three parallel
loops and two reductions), and Python reads the residual between launches.
Either way CG stops at `[simulation] cg_tolerance` (relative, preconditioned
norm) or `cg_max_iterations`. For linear springs (zero rest length) one Newton step is
exact, so the step equals the one-step map in stability.ONE_STEP.
"""
import taichi as ti

from .base import Integrator, register_integrator


@register_integrator("implicit_euler")
class ImplicitEuler(Integrator):
    order, stages = 1, 1
    scratch = ("f0", "dv", "r", "z", "p", "q", "diag")

    def __init__(self, state, arena):
        super().__init__(state, arena)
        self.rz = arena.scalar(state.real)  # r·z of the current iteration
        self.rz_start = arena.scalar(state.real)
        self.pq = arena.scalar(state.real)
        self.alpha = arena.scalar(state.real)
        self.tolerance, self.max_iterations = 1e-6, 200
        """CG stopping rule (set from [simulation] cg_tolerance, cg_max_iterations)"""
        self.counts = arena.scalar(ti.i64, 3)  # steps solved, CG iterations in all, the most in one step

    @ti.func
    def free(self, state, i):
        """Whether particle i takes part in the solve (alive and not pinned)."""
        return state.is_alive(i) and state.get("inv_mass", i) > 0

    @property
    def solves(self) -> int:
        """steps solved"""
        return int(self.counts[0])

    @property
    def iterations(self) -> int:
        """CG iterations in all"""
        return int(self.counts[1])

    @property
    def most_iterations(self) -> int:
        """the most CG iterations one step took"""
        return int(self.counts[2])

    def reset_counts(self) -> None:
        """Zero the counters behind solves, iterations and most_iterations."""
        self.counts.fill(0)

    @ti.func
    def step(self, system, step, h, check: ti.template()):
        """The whole step inside one kernel (the serial path: its loops run in order)."""
        self.prepare(system, h)
        done = 0
        while done < ti.static(self.max_iterations) and self.unconverged():
            self.cg_iteration(system, h)
            done += 1
        self.count(done)
        self.finish(system, step, h, check)

    @ti.func
    def unconverged(self):
        return self.rz_start[None] > 0 and self.rz[None] > ti.static(self.tolerance**2) * self.rz_start[None]

    @ti.func
    def count(self, done):
        self.counts[0] += 1
        self.counts[1] += done
        self.counts[2] = ti.max(self.counts[2], done)

    @ti.func
    def damping(self, system, i):
        """Σ c [N·s/m] of the unary forces' ∂f/∂v = −c I at particle i (drag): M + h c in the matrix."""
        c = ti.cast(0, system.state.real)
        for force in ti.static(system.model.unary):
            c += force.damping(i, system.state.get("mass", i))
        return c

    @ti.func
    def prepare(self, system, h):
        """f0, b = h (f0 + h ∂f/∂x v0) as the first residual, the preconditioner, z and p."""
        s = system.state
        system.accumulate_forces()
        for i in range(system.live_end()):
            self.f0[i] = system.total_force(i, s.x[i], s.v[i])
            system.clear_force(i)
            self.q[i] = ti.Vector.zero(s.real, 3)
            self.diag[i] = ti.Vector.one(s.real, 3) * (s.get("mass", i) + h * self.damping(system, i))
        for force in ti.static(self.linear):
            force.apply_jacobian(s, s.v, self.q, 1.0, 0.0)  # q = ∂f/∂x v0
        for force in ti.static(self.diagonal):
            force.jacobian_diagonal(s, self.diag, -h * h, -h)
        self.rz[None] = 0
        for i in range(system.live_end()):
            r = ti.Vector.zero(s.real, 3)
            if self.free(s, i):
                r = h * (self.f0[i] + h * self.q[i])
            self.r[i], self.dv[i] = r, ti.Vector.zero(s.real, 3)
            z = r / self.diag[i] if self.free(s, i) else r
            self.z[i], self.p[i] = z, z
            self.rz[None] += r.dot(z)
        self.rz_start[None] = self.rz[None]

    @ti.func
    def cg_iteration(self, system, h):
        """One CG iteration: q = A p; α = r·z / p·q; Δv += α p; r −= α q; z = P⁻¹ r; p = z + β p."""
        s = system.state
        for i in range(system.live_end()):
            self.q[i] = (s.get("mass", i) + h * self.damping(system, i)) * self.p[i]
        for force in ti.static(self.linear):
            force.apply_jacobian(s, self.p, self.q, -h * h, -h)
        self.pq[None] = 0
        for i in range(system.live_end()):
            if self.free(s, i):
                self.pq[None] += self.p[i].dot(self.q[i])
            else:
                self.q[i] = ti.Vector.zero(s.real, 3)
        self.alpha[None] = self.rz[None] / self.pq[None]
        rz_old = self.rz[None]
        self.rz[None] = 0
        for i in range(system.live_end()):
            alpha = self.alpha[None]
            self.dv[i] += alpha * self.p[i]
            r = self.r[i] - alpha * self.q[i]
            z = r / self.diag[i] if self.free(s, i) else r
            self.r[i], self.z[i] = r, z
            self.rz[None] += r.dot(z)
        beta = self.rz[None] / rz_old
        for i in range(system.live_end()):
            self.p[i] = self.z[i] + beta * self.p[i]

    @ti.func
    def finish(self, system, step, h, check: ti.template()):
        """v1 = v0 + Δv, x1 = x0 + h v1, then collisions, aging and the watchdog."""
        s = system.state
        for i in range(system.live_end()):
            if s.is_alive(i):
                v = s.v[i] + self.dv[i]
                x = s.x[i] + h * v
                s.x[i], s.v[i] = system.after_step(i, x, v, h, step, check)

    # -- the parallel path: one launch per pass, Python between CG iterations ------------
    @ti.kernel
    def setup_kernel(self, system: ti.template(), h: ti.f64):
        self.prepare(system, system.step_length(h))

    @ti.kernel
    def iterate_kernel(self, system: ti.template(), h: ti.f64):
        self.cg_iteration(system, system.step_length(h))

    @ti.kernel
    def finish_kernel(self, system: ti.template(), step: ti.i64, h: ti.f64, done: ti.i32, check: ti.template()):
        self.count(done)
        self.finish(system, step, system.step_length(h), check)

    def bind(self, model) -> None:
        """Note the n-ary forces that give a Jacobian (the others stay explicit); before compiling."""
        self.linear = [f for f in model.nary if f.apply_jacobian is not None]
        self.diagonal = [f for f in model.nary if f.jacobian_diagonal is not None]

    def launch(self, system, step, h, check):
        self.setup_kernel(system, h)
        start, done = self.rz_start[None], 0
        while done < self.max_iterations and start > 0 and self.rz[None] > self.tolerance**2 * start:
            self.iterate_kernel(system, h)
            done += 1
        self.finish_kernel(system, step, h, done, check)
