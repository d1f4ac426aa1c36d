"""Implicit (backward) Euler after Baraff & Witkin, *Large Steps in Cloth Simulation* (1998).

One Newton step per time step on v(t+h) = v + h M⁻¹ f(x + h v(t+h), v(t+h)):

    (M − h ∂f/∂v − h² ∂f/∂x) Δv = h (f0 + h ∂f/∂x v0),    v1 = v0 + Δv,    x1 = x0 + h v1

with f0 the force at the start of the step. ∂f/∂x and ∂f/∂v come from each
n-ary force's Jacobian (springs) and from each unary force's `damping`
(drag: ∂f/∂v = −k_d I, so drag is implicit too and limits no step); the other
unary forces and the contact forces enter f0 only (explicitly). The system A Δv = b is solved by
conjugate gradients, matrix-free (A is never assembled; only multigrid's coarse levels are,
once), preconditioned by `[simulation] cg_preconditioner`:

- "jacobi": P = diag A (M − h·diag ∂f/∂v − h²·diag ∂f/∂x);
- "gauss_seidel": symmetric Gauss–Seidel by 3×3 blocks, P = (D + L) D⁻¹ (D + U) for
  A = L + D + U (D_i = (m_i + h c_i) I + Σ over i's springs of their blocks K, A_ij = −K for
  a spring (i, j), U = Lᵀ), by Eisenstat's trick: CG on Â x̂ = b̂ with
  Â = (D + L)⁻¹ A (D + U)⁻¹, b̂ = (D + L)⁻¹ b, Δv = (D + U)⁻¹ x̂, preconditioned by D (z = D r̂;
  the same iterates as PCG on A with P). With t = (D + U)⁻¹ p, Â p = t + (D + L)⁻¹ (p − D t)
  and p − D t = U t: a backward and a forward sweep, each spring's block applied once in each,
  about one product with A (`eisenstat_iteration`). D_i⁻¹ is computed once per step (in
  float64). The sweeps run in slot order, so on the serial path;
- "multigrid": one V-cycle of smoothed-aggregation multigrid (multigrid.py) per iteration,
  its sweeps block Gauss–Seidel on the current blocks, its coarse levels built once from the
  first step's matrix. Serial (on the parallel path, each launch's work runs in one loop);
  without springs, Gauss–Seidel;
- "auto" (the default): Gauss–Seidel on the serial path, Jacobi on the parallel one.
  "gauss_seidel" on the parallel path runs each launch's work in one serial loop (one thread).

What each costs and saves, measured: docs/bench/notes.md and `bench implicit`.

Either way the stopping norm is r·P⁻¹r for the true residual r = b − A Δv (with Gauss–Seidel
r̂·D r̂, the same number). Pinned particles (inverse mass 0) and dead
slots are constraints: their Δv is held at 0 (Baraff & Witkin's filter): their
preconditioner is 0 (Jacobi's P⁻¹; Gauss–Seidel's D and D⁻¹), so their z, search direction p
and Δv stay 0. The loops stop at the
system's `live_end` (every slot from there on is dead: the unused top of the last emitter's pool).

The matrix's spring part is precomputed once per step (formulation "blocks", the
default; forces/springs.py `prepare_blocks`): each spring's 3×3 block
K = −h² ∂f_a/∂x_a − h ∂f_a/∂v_a = β I + e eᵀ, four numbers, so a CG iteration's
product is β Δp + (e·Δp) e per spring, streaming contiguous per-spring data, with
no length, direction or division. On the serial path an iteration is two passes over
the particles in slot order: (1) p = z + β_CG p, q = (M + h c) p + Σ K (p_i − p_j)
and p·q, each spring taken at its higher end (the lower end already has its new
p; its share is subtracted from its q, no per-spring store or gather); (2) Δv += α p,
r −= α q, z = P⁻¹ r and r·z. With Gauss–Seidel: three passes, the backward sweep (with
p = z + β p), the forward one (with p·q), then the same update. The vectors are (x, y, z, 0)
4-vectors (lanes.py). Formulation "walk" recomputes the Jacobian products from x in every
iteration, in a walk and a gather, then four particle loops (Jacobi only): the solve uses it
when a force gives `apply_jacobian` but no 3×3 blocks (`bind` asks each force and says which
in the run summary), and it can be set by hand before the first step, for comparison.

Small scenes (the serial path) run the whole step, CG loop included, inside
the system's serial kernel, many steps per launch. Large ones (`launch`, the
parallel path) run each CG iteration as one kernel launch (the blocks' product as
a walk by higher end and a gather, three particle loops, two reductions), and
Python reads the residual between launches.
Either way CG stops at `[simulation] cg_tolerance` (relative to the first residual, in the
preconditioned norm above) or `cg_max_iterations`. For linear springs (zero rest length) one Newton step is
exact, so the step equals `one_step`, the method's linear model (stability.py).
"""
import time

import numpy as np
import taichi as ti

from ..lanes import narrow, widen
from .base import Integrator, register_integrator
from .multigrid import Multigrid, fine_matrix, symbolic


@register_integrator("implicit_euler")
class ImplicitEuler(Integrator):
    order, stages = 1, 1
    iterative = True

    @staticmethod
    def one_step(A, y, h):
        """y' = y + h A y'  ⇒  y' = (I − h A)⁻¹ y on the linear test system (stability.py): backward
        Euler of springs, their damping and drag; one Newton step is exact on a linear system."""
        lhs = np.eye(2)[None] - h[:, None, None] * A[None]
        return np.linalg.solve(lhs, y[:, :, None])[:, :, 0]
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
        self.beta = arena.scalar(state.real)  # β of the last iteration, for the next one's p = z + β p
        for name in ("p4", "q4", "r4", "z4", "dv4", "pre4"):
            setattr(self, name, arena.vector(4, state.real, state.n))
        """the "blocks" formulation's p, q = A p, r, z, Δv and inverse diagonal as (x, y, z, 0)"""
        self.arena, self.real, self.n, self.initial = arena, state.real, state.n, state.initial
        self.mg = None
        """the multigrid hierarchy (multigrid.Multigrid), with cg_preconditioner = "multigrid" """
        self.preconditioner = "auto"
        """"jacobi", "gauss_seidel", "multigrid" or "auto" (set from [simulation] cg_preconditioner; `bind`
        resolves "auto": Gauss–Seidel on the serial path, Jacobi on the parallel one)"""
        self.formulation = "blocks"
        """"blocks": the springs' 3×3 blocks precomputed once per step, fused CG passes (the
        default); "walk": the Jacobian products recomputed from x in every iteration (the
        formulation before, kept for comparison). Read when the kernels compile."""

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
        done = 0
        if ti.static(self.multigrid):
            done = self.multigrid_solve(system, h)
        elif ti.static(self.formulation == "blocks"):
            self.prepare_blocks(system, h)
            while done < ti.static(self.max_iterations) and self.unconverged():
                self.swept_iteration(system, h)
                done += 1
            self.recover(system)
        else:
            self.prepare(system, h)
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
        for force in ti.static(system.parts.unary):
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

    # -- the precomputed blocks ("blocks") ------------------------------------------------
    # Per-particle vectors as (x, y, z, 0) (lanes.py): p4, q4 = A p, r4, z4, dv4, and pre4, the
    # Jacobi preconditioner's inverse diagonal, 0 at particles that are not free: there z = 0, so
    # p = 0 and Δv stays 0, whatever r is (r is not used there: it enters only through z).
    @ti.func
    def precondition(self, i, r):
        """z = P⁻¹ r at particle i (0 where it is not free), r and z as 4-vectors; with
        Gauss–Seidel z = D_i r̂ (D_i the diagonal block: Eisenstat's form, see `eisenstat_iteration`)."""
        if ti.static(self.gauss_seidel):
            return self.block_apply(self.dblock, i, r)
        else:
            return self.pre4[i] * r

    @ti.func
    def block_apply(self, blocks: ti.template(), i, u):
        """blocks[i] u for a 3×3 block and a 4-vector u, as a 4-vector."""
        return widen(blocks[i] @ narrow(u))

    @ti.func
    def prepare_blocks(self, system, h):
        """f0; every spring's block of A (forces/springs.py) and ∂f/∂x v0 in one walk; then per
        particle b = h (f0 + h ∂f/∂x v0) as the first residual, the preconditioner (from the
        blocks), z; p = 0 and β = 0 (the first iteration's p = z + β p is z)."""
        s = system.state
        system.accumulate_forces()
        for i in range(system.live_end()):
            self.f0[i] = system.total_force(i, s.x[i], s.v[i])
            system.clear_force(i)
        for force in ti.static(self.linear):
            force.prepare_blocks(s, h, s.v)
        self.rz[None] = 0
        for i in range(system.live_end()):
            r = ti.Vector.zero(s.real, 4)
            block = ti.Matrix.zero(s.real, 3, 3)  # D_i, 0 where i is not free
            if self.free(s, i):
                jv = ti.Vector.zero(s.real, 3)
                block = (s.get("mass", i) + h * self.damping(system, i)) * ti.Matrix.identity(s.real, 3)
                for force in ti.static(self.linear):
                    jv += force.gather(s, i)
                    block += force.block_diagonal(i)
                r = widen(h * (self.f0[i] + h * jv))
            if ti.static(self.diagonal_blocks):
                self.dblock[i] = block
                self.dinverse[i] = ti.cast(ti.cast(block, ti.f64).inverse(), s.real) if self.free(s, i) else block
                if ti.static(self.gauss_seidel):
                    r = self.solve_lower(i, r, self.r4)  # b̂ = (D + L)⁻¹ b (this loop runs in slot order)
            else:
                pre = ti.Vector.zero(s.real, 4)
                if self.free(s, i):
                    pre = ti.Vector([1 / block[0, 0], 1 / block[1, 1], 1 / block[2, 2], 0])
                self.pre4[i] = pre
            z = ti.Vector.zero(s.real, 4)  # multigrid: z = B r after this loop
            if ti.static(not self.multigrid):
                z = self.precondition(i, r)
            self.r4[i], self.z4[i] = r, z
            self.dv4[i], self.p4[i] = ti.Vector.zero(s.real, 4), ti.Vector.zero(s.real, 4)
            self.rz[None] += r.dot(z)
        self.rz_start[None] = self.rz[None]  # multigrid: 0 until its first cycle (precondition_multigrid)
        self.beta[None] = 0

    @ti.func
    def swept_iteration(self, system, h):
        """One CG iteration on the serial path, with the chosen preconditioner."""
        if ti.static(self.gauss_seidel):
            self.eisenstat_iteration(system)
        else:
            self.jacobi_iteration(system, h)

    @ti.func
    def jacobi_iteration(self, system, h):
        """One Jacobi-preconditioned CG iteration, two passes in slot order: `product_pass`, then
        α = r·z / p·q; Δv += α p; r −= α q; z = P⁻¹ r and r·z; β = r·z / (the last r·z)."""
        self.update(system, self.rz[None] / self.product_pass(system, h))

    @ti.func
    def multigrid_solve(self, system, h):
        """The serial path's whole solve with multigrid, the V-cycle at one place in the code (each
        copy of it is seconds of compiling): `prepare_blocks`, then z = B r and the stopping test,
        then an iteration's descent, until converged. Returns the iterations."""
        self.prepare_blocks(system, h)
        done, going = 0, True
        while going:
            self.precondition_multigrid(system)
            if done < ti.static(self.max_iterations) and self.unconverged():
                self.descend(system, h)
                done += 1
            else:
                going = False
        return done

    @ti.func
    def multigrid_iteration(self, system, h):
        """One CG iteration preconditioned by a V-cycle (the parallel path's launch): the descent,
        then z = B r."""
        self.descend(system, h)
        self.precondition_multigrid(system)

    @ti.func
    def descend(self, system, h):
        """`product_pass`; α = r·z / p·q; Δv += α p; r −= α q."""
        alpha = self.rz[None] / self.product_pass(system, h)
        for i in range(system.live_end()):
            self.dv4[i] += alpha * self.p4[i]
            self.r4[i] -= alpha * self.q4[i]

    @ti.func
    def precondition_multigrid(self, system):
        """z = B r (multigrid.py) and r·z; β = r·z / the last r·z. The first after
        `prepare_blocks` (r·z_start still 0) sets the start instead, with β = 0."""
        rz = self.mg.cycle(self, system.live_end())
        if self.rz_start[None] > 0:
            self.beta[None] = rz / self.rz[None]
        else:
            self.rz_start[None] = rz
        self.rz[None] = rz

    @ti.func
    def product_pass(self, system, h):
        """p = z + β p, q = A p and p·q (returned), each spring's product at its higher end
        (Springs.block_sweep), in slot order."""
        s = system.state
        beta = self.beta[None]
        pq = ti.cast(0, s.real)
        for j in range(system.live_end()):
            p = self.z4[j] + beta * self.p4[j]  # 0 where j is not free (z = 0, p was 0)
            mh = s.get("mass", j) + h * self.damping(system, j)
            q = mh * p
            pq_j = mh * p.dot(p)
            for force in ti.static(self.linear):
                c, e = force.block_sweep(j, p, self.p4, self.q4)
                q += c
                pq_j += e
            self.p4[j], self.q4[j] = p, q
            pq += pq_j
        return pq

    # -- symmetric Gauss–Seidel with Eisenstat's trick (the serial path) ---------------
    # A = L + D + U by 3×3 blocks: D_i = (m_i + h c_i) I + Σ over i's springs of K, A_ij = −K for a
    # spring (i, j), U = Lᵀ. Preconditioner M = (D + L) D⁻¹ (D + U): CG runs on
    #     Â x̂ = b̂,   Â = (D + L)⁻¹ A (D + U)⁻¹,   b̂ = (D + L)⁻¹ b,   Δv = (D + U)⁻¹ x̂,
    # preconditioned by D (z = D r̂): the same iterates as PCG on A with M, and r̂·D r̂ = r·M⁻¹ r
    # for the true residual r = b − A Δv. Since A = (D + L) + (D + U) − D, with t = (D + U)⁻¹ p,
    #     Â p = t + (D + L)⁻¹ (p − D t),   p − D t = U t,
    # one backward and one forward sweep, each spring's block applied once in each: about the
    # cost of one product with A. Here r4 holds r̂, dv4 x̂ (Δv after `recover`), q4 Â p (t
    # during the sweeps); w4 the forward sweep's w ((D + U) t − p = −U t during them).
    # Pinned and dead slots: D_i = D_i⁻¹ = 0, so their t, w, z, p and Δv stay 0.
    @ti.func
    def solve_lower(self, i, rhs, u: ti.template()):
        """Row i of u = (D + L)⁻¹ rhs, u_j known for j < i: D_i⁻¹ (rhs_i + Σ_{j<i} K u_j)."""
        total = rhs
        for force in ti.static(self.linear):
            total += force.lower_sum(i, u)
        return self.block_apply(self.dinverse, i, total)

    @ti.func
    def solve_upper(self, i, rhs, u: ti.template()):
        """Row i of u = (D + U)⁻¹ rhs, u_j known for j > i: D_i⁻¹ (rhs_i + Σ_{j>i} K u_j); also
        returns Σ_{j>i} K u_j (= −(U u)_i)."""
        above = ti.Vector.zero(self.real, 4)
        for force in ti.static(self.linear):
            above += force.upper_sum(i, u)
        return self.block_apply(self.dinverse, i, rhs + above), above

    @ti.func
    def backward_sweep(self, system):
        """Slots from the top down: p = z + β p; t = (D + U)⁻¹ p into q4; −U t into w4."""
        n = system.live_end()
        beta = self.beta[None]
        for k in range(n):
            i = n - 1 - k
            p = self.z4[i] + beta * self.p4[i]
            t, above = self.solve_upper(i, p, self.q4)
            self.p4[i], self.q4[i], self.w4[i] = p, t, above

    @ti.func
    def forward_sweep(self, system):
        """Slots in order: w = (D + L)⁻¹ (U t); q = Â p = t + w; returns p·q."""
        pq = ti.cast(0, self.real)
        for i in range(system.live_end()):
            w = self.solve_lower(i, -self.w4[i], self.w4)
            q = self.q4[i] + w
            self.w4[i], self.q4[i] = w, q
            pq += self.p4[i].dot(q)
        return pq

    @ti.func
    def eisenstat_iteration(self, system):
        """One CG iteration on Â x̂ = b̂ preconditioned by D: p = z + β p and q = Â p in two
        sweeps; then `update` (α = r̂·z / p·q; x̂ += α p; r̂ −= α q; z = D r̂; β)."""
        self.backward_sweep(system)
        self.update(system, self.rz[None] / self.forward_sweep(system))

    @ti.func
    def recover(self, system):
        """With Gauss–Seidel: Δv = (D + U)⁻¹ x̂, in place (a backward sweep); else nothing."""
        if ti.static(self.gauss_seidel):
            n = system.live_end()
            for k in range(n):
                i = n - 1 - k
                self.dv4[i], _ = self.solve_upper(i, self.dv4[i], self.dv4)

    @ti.func
    def update(self, system, alpha):
        """Δv += α p; r −= α q; z = P⁻¹ r; r·z; β for the next p = z + β p."""
        rz = ti.cast(0, system.state.real)
        for i in range(system.live_end()):
            rz += self.update_particle(i, alpha)
        self.beta[None] = rz / self.rz[None]
        self.rz[None] = rz

    @ti.func
    def update_particle(self, i, alpha):
        """Δv += α p; r −= α q; z = P⁻¹ r at particle i; returns its r·z."""
        self.dv4[i] += alpha * self.p4[i]
        r = self.r4[i] - alpha * self.q4[i]
        z = self.precondition(i, r)
        self.r4[i], self.z4[i] = r, z
        return r.dot(z)

    @ti.func
    def parallel_iteration(self, system, h):
        """One CG iteration on the parallel path (one launch): p = z + β p and (m + h c) p;
        the springs' blocks' product (Springs.block_walk), gathered with p·q; the update."""
        s = system.state
        beta = self.beta[None]
        for i in range(system.live_end()):
            p = self.z4[i] + beta * self.p4[i]
            self.p4[i] = p
            self.q4[i] = (s.get("mass", i) + h * self.damping(system, i)) * p
        for force in ti.static(self.linear):
            force.block_walk(s, self.p4)
        self.pq[None] = 0
        for i in range(system.live_end()):
            q = self.q4[i]
            for force in ti.static(self.linear):
                q += widen(force.block_gather(i))
            self.q4[i] = q
            self.pq[None] += self.p4[i].dot(q)
        self.alpha[None] = self.rz[None] / self.pq[None]
        self.parallel_update(system, self.alpha[None])

    @ti.func
    def parallel_update(self, system, alpha):
        """`update` with r·z summed across threads."""
        rz_old = self.rz[None]
        self.rz[None] = 0
        for i in range(system.live_end()):
            self.rz[None] += self.update_particle(i, alpha)
        self.beta[None] = self.rz[None] / rz_old

    @ti.func
    def delta_v(self, i):
        """The solve's Δv at particle i."""
        if ti.static(self.formulation == "blocks"):
            return narrow(self.dv4[i])
        else:
            return self.dv[i]

    @ti.func
    def finish(self, system, step, h, check: ti.template()):
        """v1 = v0 + Δv, x1 = x0 + h v1, then collisions, aging and the watchdog."""
        s = system.state
        for i in range(system.live_end()):
            if s.is_alive(i):
                v = s.v[i] + self.delta_v(i)
                x = s.x[i] + h * v
                s.x[i], s.v[i] = system.after_step(i, x, v, h, step, check)

    # -- the parallel path: one launch per pass, Python between CG iterations ------------
    # (Gauss–Seidel's sweeps run in slot order: there each kernel's work is one serial loop's body)
    @ti.kernel
    def setup_kernel(self, system: ti.template(), h: ti.f64):
        if ti.static(self.diagonal_blocks):
            ti.loop_config(serialize=True)
            for _ in range(1):
                self.prepare_blocks(system, system.step_length(h))
                if ti.static(self.multigrid):
                    self.precondition_multigrid(system)
        elif ti.static(self.formulation == "blocks"):
            self.prepare_blocks(system, system.step_length(h))
        else:
            self.prepare(system, system.step_length(h))

    @ti.kernel
    def iterate_kernel(self, system: ti.template(), h: ti.f64):
        if ti.static(self.gauss_seidel):
            ti.loop_config(serialize=True)
            for _ in range(1):
                self.eisenstat_iteration(system)
        elif ti.static(self.multigrid):
            ti.loop_config(serialize=True)
            for _ in range(1):
                self.multigrid_iteration(system, system.step_length(h))
        elif ti.static(self.formulation == "blocks"):
            self.parallel_iteration(system, system.step_length(h))
        else:
            self.cg_iteration(system, system.step_length(h))

    @ti.kernel
    def finish_kernel(self, system: ti.template(), step: ti.i64, h: ti.f64, done: ti.i32, check: ti.template()):
        self.count(done)
        if ti.static(self.gauss_seidel):
            ti.loop_config(serialize=True)
            for _ in range(1):
                self.recover(system)
        self.finish(system, step, system.step_length(h), check)

    def configure(self, settings) -> None:
        """CG's stopping rule and preconditioner from [simulation] (compiled in)."""
        self.tolerance, self.max_iterations = settings.cg_tolerance, settings.cg_max_iterations
        self.preconditioner = settings.cg_preconditioner  # "auto" resolved by `bind`

    def bind(self, parts, serial: bool = True) -> None:
        """Ask each n-ary force what it offers: those with a Jacobian are implicit, the others
        explicit; the "blocks" formulation when every implicit one offers 3×3 blocks, else the
        "walk" products. Then the preconditioner ("auto": Gauss–Seidel where the step runs
        serially). `choice` says which and why (the run summary prints it); before compiling."""
        self.linear = [f for f in parts.nary if f.offers("apply_jacobian")]
        self.diagonal = [f for f in parts.nary if f.offers("jacobian_diagonal")]
        asked = self.preconditioner
        without_blocks = sorted({f.type_name for f in self.linear if not f.offers("prepare_blocks")})
        if without_blocks:
            self.formulation = "walk"  # a force without precomputed blocks: the generic products
        if self.preconditioner == "auto":
            self.preconditioner = "gauss_seidel" if serial else "jacobi"
        if self.preconditioner == "multigrid" and (self.layout.worlds > 1 or not self.linear):
            self.preconditioner = "gauss_seidel"  # one hierarchy per world is not built; no springs: no levels
        if self.formulation == "walk":
            self.preconditioner = "jacobi"  # the walks have no blocks to sweep with
        self.choice = self.explain(asked, serial, without_blocks,
                                   sorted({f.type_name for f in parts.nary if f not in self.linear}))
        """one line: the formulation and preconditioner chosen, and why"""
        if self.formulation == "blocks":
            for force in self.linear:
                force.make_blocks(self.arena)
        if self.preconditioner in ("gauss_seidel", "multigrid"):
            self.dblock, self.dinverse = (self.arena.matrix(3, 3, self.real, self.n) for _ in range(2))
            """D_i and D_i⁻¹ per particle (0 where it is not free), written by `prepare_blocks`"""
            self.w4 = self.arena.vector(4, self.real, self.n)
        if self.preconditioner == "multigrid":
            free = (np.asarray(self.initial["inv_mass"]) > 0) & (np.asarray(self.initial["alive"]) != 0)
            pairs = np.concatenate([force.pairs for force in self.linear])
            rest = np.concatenate([force.initial["rest"] for force in self.linear])
            self.mg = Multigrid(symbolic(self.n, pairs, np.asarray(rest, np.float64), free), self.n, self.real, self.arena)
        self.arena = None  # fields are made before the arena is finalised, and only here

    def explain(self, asked: str, serial: bool, without_blocks: list, explicit: list) -> str:
        """The `choice` line: formulation, preconditioner and the forces left explicit, each with its reason."""
        if not self.linear:
            how = "no n-ary force gives a Jacobian: only drag is implicit"
        elif self.formulation == "blocks":
            how = "3×3 blocks of the springs precomputed once per step (formulation \"blocks\")"
        elif without_blocks:
            how = (f"Jacobian products recomputed every CG iteration (formulation \"walk\"), because "
                   f"{', '.join(without_blocks)} gives a Jacobian but no 3×3 blocks (NaryForce.prepare_blocks)")
        else:
            how = "Jacobian products recomputed every CG iteration (formulation \"walk\", set by hand)"
        if self.formulation == "walk" and asked != "jacobi":
            why = "the walk has no blocks to sweep with" + (f"; {asked} was asked" if asked != "auto" else "")
        elif asked == "auto":
            why = f"auto: the step runs {'serially' if serial else 'in parallel'}"
        elif asked != self.preconditioner:
            why = f"{asked} was asked; multigrid needs springs in a single world"
        else:
            why = "as asked"
        line = f"{how}; CG preconditioner {self.preconditioner.replace('_', '-')} ({why})"
        if explicit:
            line += f"; explicit (no Jacobian): {', '.join(explicit)}"
        return line

    def summary(self) -> str:
        """CG iterations per step so far, and the formulation chosen (`choice`)."""
        if not self.solves:
            return f"implicit Euler: {self.choice}"
        return (f"CG {self.iterations / self.solves:.1f} iterations per step (at most {self.most_iterations}); "
                f"implicit Euler: {self.choice}")

    @property
    def multigrid(self) -> bool:
        """Whether CG is preconditioned by a multigrid V-cycle (read when the kernels compile)."""
        return self.preconditioner == "multigrid" and self.formulation == "blocks"

    @property
    def diagonal_blocks(self) -> bool:
        """Whether `prepare_blocks` keeps D_i and D_i⁻¹ (Gauss–Seidel's and multigrid's sweeps)."""
        return self.gauss_seidel or self.multigrid

    @ti.kernel
    def blocks_kernel(self, system: ti.template(), h: ti.f64):
        ti.loop_config(serialize=True)
        for _ in range(1):
            self.prepare_blocks(system, system.step_length(h))

    def before_advance(self, system, h: float) -> None:
        """Before the first steps, with multigrid: the hierarchy's numbers from this state's
        matrix (once, and again when the step h [s] changes; `reset` keeps them)."""
        if self.multigrid and (not self.mg.ready or self.mg.h != h):
            self.build_multigrid(system, h)

    def build_multigrid(self, system, h: float) -> float:
        """The hierarchy's numbers from the matrix at the current state and step h [s]: the
        blocks (a kernel), the fine matrix and the coarse levels (numpy). Returns its seconds."""
        start = time.perf_counter()
        self.blocks_kernel(system, h)
        self.mg.build(fine_matrix(self.n, self.dblock.to_numpy(), self.linear), self.dinverse.to_numpy())
        self.mg.h = h
        self.mg.seconds = time.perf_counter() - start
        return self.mg.seconds

    @property
    def gauss_seidel(self) -> bool:
        """Whether CG is preconditioned by symmetric Gauss–Seidel (read when the kernels compile:
        the "blocks" formulation only; "walk", set after `bind`, runs Jacobi)."""
        return self.preconditioner == "gauss_seidel" and self.formulation == "blocks"

    def launch(self, system, step, h, check):
        self.setup_kernel(system, h)
        start, done = self.rz_start[None], 0
        while done < self.max_iterations and start > 0 and self.rz[None] > self.tolerance**2 * start:
            self.iterate_kernel(system, h)
            done += 1
        self.finish_kernel(system, step, h, done, check)
