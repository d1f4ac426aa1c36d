"""Damped springs between particle pairs: the first n-ary force.

For a spring between a and b with l = x_a − x_b, L = |l|, d = l/L, Δv = v_a − v_b
and rest length r:

    f_a = −[k_s (L − r) + k_d (Δv·d)] d,    f_b = −f_a.

Two passes, no atomic adds. `precompute` walks the springs grouped by first end
(an adjacency list, CSR, with each spring's parameters in its slot), computing
each spring once: a's share is summed per particle, b's (−f_a) left in a slot
of b's own list. `gather(i)` then sums particle i's shares inside the system's
per-particle loop (the integrator's stage), so spring forces never go through
the accumulator field; `accumulate` does both, for code that wants it filled.
The Jacobian products take the same walk. A spring's "first end" is its lower
slot (a spring's force is odd in the order of its ends, so which end is called
a changes nothing but the order of the sums).

One pass on the serial path (`sweep`, system.py): the per-particle loop runs in
slot order, so when particle i's turn comes, its springs to higher slots j > i
still see j at the start of the substep. i computes them there, keeps f_a, and
leaves −f_a in `pending[j]`, which j reads on its own turn: x and v are read
once per particle and substep, nothing is stored per spring (at dim 256 the
walk's per-spring slots are ~5 MB; `pending`'s live part is two grid rows).
The sweep runs on the system's 4-lane copies of x and v (x4, v4, lanes.py).

Jacobians (Baraff & Witkin 1998), for implicit solvers, per spring and end a:

    ∂f_a/∂x_a = −k_s [d dᵀ + (1 − r/L)(I − d dᵀ)],    ∂f_a/∂v_a = −k_d d dᵀ,

with ∂f_a/∂x_b = −∂f_a/∂x_a (likewise for v). The damping term's dependence on
x is left out, as in Baraff & Witkin, which keeps the matrices symmetric. The
transverse factor (1 − r/L) is clamped at 0 for compressed springs (L < r), as
Choi & Ko (2002) do: unclamped, a crumpled cloth (a drape, a fold) makes
M − h²∂f/∂x indefinite and CG breaks down; clamped, it stays positive definite.

Precomputed blocks (`prepare_blocks`, once per Newton step): a spring's share of the step's
matrix A = M − h ∂f/∂v − h² ∂f/∂x is (e_a − e_b)(e_a − e_b)ᵀ ⊗ K with

    K = −h² ∂f_a/∂x_a − h ∂f_a/∂v_a = β I + e eᵀ,
    β = h² k_s s,   e = √(h² k_s (1 − s) + h k_d) d,   s = max(1 − r/L, 0),

four numbers (e, β) per spring, kept in the spring's incoming slot (grouped by its second,
higher, end). A product is then c = K (u_b − u_a) = β Δu + (e·Δu) e per spring: no length,
direction or division per CG iteration. (k_s, k_d, r ≥ 0, as the scene schema requires,
make h² k_s (1 − s) + h k_d ≥ 0; it is clamped at 0 for the square root.) On the serial path
`block_sweep` handles each spring at its higher end b in the particle loop (slot order), where
a < b has already been visited: b's share is summed, a's subtracted from a's running sum.
For Gauss–Seidel sweeps, `lower_sum` and `upper_sum` give Σ K u_j over a particle's springs to
lower and to higher slots, and `block_diagonal` the 3×3 sum of its blocks (A's diagonal block
less the mass and drag).
"""

import numpy as np
import taichi as ti

from ..frozen import Frozen
from ..lanes import narrow
from ..params import ParamsModel
from ..record import numpy_dtype
from ...registry import register_scene_part
from ..parts import PartSpec
from .base import NaryForce, grouped


class SpringValues:
    """One spring parameter (ks, kd or rest) seen in the original spring order, (S,): what
    `to_numpy`, `from_numpy` and `fill` read and write, whatever order the fields keep."""

    def __init__(self, springs: "Springs", name: str):
        self.springs, self.name = springs, name

    def to_numpy(self) -> np.ndarray:
        return self.springs.arrays()[self.name]

    def from_numpy(self, values) -> None:
        values = np.asarray(values)
        if values.shape != (self.springs.count,):
            raise ValueError(f"springs.{self.name}: expected shape ({self.springs.count},), got {values.shape}")
        self.springs.set_springs(**{self.name: values})

    def fill(self, value) -> None:
        self.springs.set_springs(**{self.name: value})


@register_scene_part(10)
@ti.data_oriented
class Springs(NaryForce):
    """All of a scene's springs, stored by first end: slot k (out_offsets[i] ≤ k <
    out_offsets[i+1]) is a spring whose first end is particle i (pairs[s, 0] = i), in
    spring order, with its second end `other[k]` and its ks [N/m], kd [N·s/m] and rest
    length [m] in the same slot, so a particle's walk over its springs reads memory in
    order. Each spring also has a slot among its second end's springs (`incoming`,
    in_offsets), where the walk leaves what the second end gets."""

    type_name = "springs"
    by_world = True
    """its step passes (precompute, gather) can run one batched world at a time (`walk`)"""
    conservative = True
    """U = ½ k_s (L − r)² per spring; its damping k_d (Δv·d) has none (energy.py notes it)"""

    def __init__(self, pairs: np.ndarray, ks: np.ndarray, kd: np.ndarray, rest: np.ndarray, n: int, real, arena):
        """pairs (S, 2) int; ks [N/m], kd [N·s/m], rest [m] each (S,); n particle slots."""
        super().__init__(ParamsModel(), real, arena)
        self.count, self.n, self.real = len(pairs), n, real
        self.spring_count = self.count
        self.pairs = pairs
        self.initial = {"ks": ks, "kd": kd, "rest": rest}
        first, second = pairs.min(axis=1), pairs.max(axis=1)  # the lower slot first (see the module docstring)
        by_first, out_offsets = grouped(first, n)  # the spring in each slot
        # each slot's place among its second end's springs: in slot order, the order the sweep leaves them
        by_second, in_offsets = grouped(second[by_first], n)
        incoming_slot = np.empty(self.count, np.int64)
        incoming_slot[by_second] = np.arange(self.count)
        self.slot_spring = by_first
        """the spring (index in `pairs`) in each slot, (S,)"""
        self.spring_slot = np.empty(self.count, np.int64)
        """the slot of each spring, (S,)"""
        self.spring_slot[by_first] = np.arange(self.count)
        lower = np.empty(self.count, np.int64)
        lower[incoming_slot] = first[by_first]
        self.adjacency = {
            "out_offsets": out_offsets,
            "other": second[by_first],
            "incoming_slot": incoming_slot,
            "in_offsets": in_offsets,
            "lower": lower,
        }
        self.slot_ks = arena.scalar(real, self.count)
        """k_s [N/m] per slot (S,), in slot order"""
        self.slot_kd = arena.scalar(real, self.count)
        """k_d [N·s/m] per slot (S,)"""
        self.slot_rest = arena.scalar(real, self.count)
        """rest length [m] per slot (S,)"""
        self.out_offsets = arena.scalar(ti.i32, n + 1)
        self.other = arena.scalar(ti.i32, self.count)
        self.incoming_slot = arena.scalar(ti.i32, self.count)
        self.in_offsets = arena.scalar(ti.i32, n + 1)
        self.lower = arena.scalar(ti.i32, self.count)
        """per incoming slot (a spring among its second end's): its first end, the lower slot"""
        self.block = None
        """per incoming slot, for implicit solvers: the spring's 3×3 block (e, β) of the Newton
        step's matrix, made by `make_blocks` and written by `prepare_blocks`"""
        self.own = arena.vector(3, real, n)
        """per particle: the sum over the springs it is the first end of, from the last walk"""
        self.incoming = arena.vector(3, real, self.count)
        """per spring, at its second end's slot: what that end gets, from the last walk"""
        self.pending = None
        """per particle, during a sweep: the sum of what its springs from lower slots left it [N],
        as (x, y, z, 0) (lanes.py); made by `prepare_sweep` only when the system sweeps"""
        self.ks, self.kd, self.rest = (SpringValues(self, name) for name in ("ks", "kd", "rest"))
        """the parameters in the original spring order (S,): .to_numpy(), .from_numpy(values), .fill(value)"""
        self.slots = {"ks": self.slot_ks, "kd": self.slot_kd, "rest": self.slot_rest}
        self.constants = {}
        """parameters compiled in by `freeze` (the same for every spring), by name"""

    @classmethod
    def from_scene(cls, model) -> list[PartSpec]:
        """One part for all the scene's springs ([[springs]] sets and the meshes'), if it has any."""
        if not model.scene.springs and not len(model.springs["pairs"]):
            return []
        return [PartSpec(cls, data={**model.springs, "n": model.n}, where=("springs",))]

    @classmethod
    def make(cls, spec: PartSpec, making) -> "Springs":
        d = spec.data
        return cls(d["pairs"], d["ks"], d["kd"], d["rest"], d["n"], making.real, making.arena)

    def arrays(self) -> dict[str, np.ndarray]:
        """The live parameters as float64 numpy in the original spring order: pairs, ks, kd,
        rest (as the Model's springs, build.py)."""
        out = {name: getattr(self, f"slot_{name}").to_numpy()[self.spring_slot].astype(np.float64)
               for name in ("ks", "kd", "rest")}
        out["pairs"] = self.pairs
        return out

    def set_springs(self, **values) -> None:
        """Change ks, kd or rest (keywords) without recompiling: a scalar for every spring, or
        one value per spring (S,) in the original spring order."""
        dtype = numpy_dtype(self.real)
        for name, value in values.items():
            if name not in self.initial:
                raise KeyError(f"springs have no parameter {name!r} (ks, kd, rest)")
            if name in self.constants:
                raise ValueError(f"springs.{name} is compiled in (this Simulation was built with tunable=False)")
            per_spring = np.broadcast_to(np.asarray(value, dtype=np.float64), (self.count,))
            getattr(self, f"slot_{name}").from_numpy(np.ascontiguousarray(per_spring[self.slot_spring], dtype=dtype))

    def upload(self) -> None:
        """Write parameters and the adjacency list (after the arena is finalised)."""
        if not self.count:
            return  # every walk is empty (the offsets stay 0)
        self.set_springs(**self.initial)
        for name, values in self.adjacency.items():
            getattr(self, name).from_numpy(values.astype(np.int32))

    def freeze(self) -> None:
        """For runs nothing tunes: compile in each parameter that is the same for every spring."""
        for name, values in self.initial.items():
            if self.count and np.all(values == values[0]):
                self.constants[name] = Frozen(float(values[0]), self.real)

    @ti.func
    def param(self, name: ti.template(), k):
        """Parameter `name` of slot k's spring: its field, or the constant compiled in."""
        if ti.static(name in self.constants):
            return self.constants[name][None]
        else:
            return ti.static(self.slots[name])[k]

    # -- one walk over the springs, each once; then each particle sums what it got -------
    @ti.func
    def walk(self, state, kind: ti.template(), u: ti.template(), a, b):
        """One pass over the springs, each once, from its first end: c = the `kind` term
        ("force", "jacobian" or "diagonal") of slot k's spring (zero where an end is dead);
        the first end gets c (summed into own), the second end −c (+c for the diagonal),
        left in incoming at its slot. Inside a loop over batched worlds (fields.WorldLayout):
        world w's first ends only, w·n ≤ i < (w+1)·n (a world's springs never leave it)."""
        if ti.static(self.layout.in_world_loop):
            w = self.layout.current
            for i in range(w * self.layout.size, (w + 1) * self.layout.size):
                self.walk_from(state, kind, u, a, b, i)
        else:
            for i in range(state.n):
                self.walk_from(state, kind, u, a, b, i)

    @ti.func
    def walk_from(self, state, kind: ti.template(), u: ti.template(), a, b, i):
        """The walk's springs whose first end is particle i (slots out_offsets[i] … out_offsets[i+1] − 1)."""
        total = ti.Vector.zero(state.real, 3)
        for k in range(self.out_offsets[i], self.out_offsets[i + 1]):
            j = self.other[k]
            c = ti.Vector.zero(state.real, 3)
            if state.is_alive(i) and state.is_alive(j):
                c = self.term(state, kind, k, i, j, u, a, b)
            total += c
            self.incoming[self.incoming_slot[k]] = c if ti.static(kind == "diagonal") else -c
        self.own[i] = total

    @ti.func
    def term(self, state, kind: ti.template(), k, i, j, u: ti.template(), a, b):
        """Slot k's spring between i (first end) and j, l = x_i − x_j, L = |l|:
        "force": f_i [N] = −[k_s (1 − r/L) + k_d (Δv·l)/L²] l  (= −[k_s (L − r) + k_d (Δv·d)] d);
        "jacobian": a·∂f_i/∂x_i (u_i − u_j) + b·∂f_i/∂v_i (u_i − u_j);
        "diagonal": the diagonal of a·∂f_i/∂x_i + b·∂f_i/∂v_i."""
        c = ti.Vector.zero(state.real, 3)
        if ti.static(kind == "force"):
            c = self.force_term(k, state.x[i], state.v[i], state.x[j], state.v[j])
        else:
            l = state.x[i] - state.x[j]
            length = l.norm()
            if length > 0:
                stretch = ti.max(1 - self.param("rest", k) / length, 0.0)  # compressed: 0 (see the docstring)
                if ti.static(kind == "jacobian"):
                    d = l / length
                    du = u[i] - u[j]
                    along = d.dot(du) * d
                    c = -a * self.param("ks", k) * (along + stretch * (du - along)) - b * self.param("kd", k) * along
                else:
                    d2 = (l / length) ** 2
                    c = -a * self.param("ks", k) * (d2 + stretch * (1 - d2)) - b * self.param("kd", k) * d2
        return c

    @ti.func
    def force_term(self, k, xi, vi, xj, vj):
        """f_i [N] of slot k's spring between i at (xi, vi) and j at (xj, vj), l = xi − xj:
        −[k_s (1 − r/L) + k_d (Δv·l)/L²] l  (= −[k_s (L − r) + k_d (Δv·d)] d)."""
        l = xi - xj
        # L² floored at 1e-30 m²: coincident ends give 0 (c ∝ l) without a branch (6% of a cloth step)
        w = 1 / ti.sqrt(ti.max(l.dot(l), 1e-30))
        dv = vi - vj
        return -(self.param("ks", k) * (1 - self.param("rest", k) * w) + self.param("kd", k) * dv.dot(l) * w * w) * l

    def prepare_sweep(self, arena) -> None:
        """Make the sweep's per-particle sums (system.py calls this when its serial launch sweeps)."""
        self.pending = arena.vector(4, self.real, self.n)

    @ti.func
    def sweep(self, state, i, x, v, x4: ti.template(), v4: ti.template()):
        """Particle i's spring force [N] in a sweep, x [m] and v [m/s] its start-of-substep state
        as (x, y, z, 0); returns (fx, fy, fz, 0). x4, v4: every particle's (x, v) as 4-vectors,
        which the particle loop updates as it goes. The loop visits the slots in ascending order,
        one at a time (system.py): i's springs to higher slots j are computed now (j's turn is
        still to come: x4[j], v4[j] are its start-of-substep state too), −f_i left in
        pending[j]; plus what i's springs from lower slots left in pending[i], which is emptied
        for the next sweep. The same springs as `precompute` + `gather`, summed in another order."""
        f = ti.Vector.zero(state.real, 4)
        for k in range(self.out_offsets[i], self.out_offsets[i + 1]):
            j = self.other[k]
            c = ti.Vector.zero(state.real, 4)
            if state.is_alive(j):  # i is alive: the particle loop skips dead slots
                c = self.force_term(k, x, v, x4[j], v4[j])  # the 4th lane: (0 − 0)·… = 0
            f += c
            # a plain load and store: `-=` on a field would be an atomic (a compare-and-swap loop
            # per lane) in the batched worlds' parallel world loop, though each world's slots are
            # one task's (the sweep took 3× the CPU time with it)
            self.pending[j] = self.pending[j] - c
        f += self.pending[i]
        self.pending[i] = ti.Vector.zero(state.real, 4)
        return f

    @ti.func
    def clear_pending(self, i):
        """Before a serial launch's sweeps: nothing left for particle i."""
        self.pending[i] = ti.Vector.zero(self.real, 4)

    @ti.func
    def gather(self, state, i):
        """What particle i got from the last walk ([N] for the forces): the sum over the
        springs it is the first end of, then its incoming ones, in spring order."""
        f = self.own[i]
        for k in range(self.in_offsets[i], self.in_offsets[i + 1]):
            f += self.incoming[k]
        return f

    @ti.func
    def precompute(self, state):
        """The walk of the spring forces, read by `gather`."""
        self.walk(state, "force", state.v, 0, 0)

    @ti.func
    def accumulate(self, state):
        self.precompute(state)
        for i in range(state.n):
            if state.is_alive(i):
                state.f[i] += self.gather(state, i)

    @ti.func
    def apply_jacobian(self, state, u: ti.template(), out: ti.template(), a, b):
        """out[i] += a·(∂f/∂x u)[i] + b·(∂f/∂v u)[i] for every living particle i
        (∂f_j/∂x_i = −∂f_i/∂x_i for a spring's two ends, likewise for v)."""
        self.walk(state, "jacobian", u, a, b)
        for i in range(state.n):
            if state.is_alive(i):
                out[i] += self.gather(state, i)

    @ti.func
    def jacobian_diagonal(self, state, out: ti.template(), a, b):
        """out[i] += the diagonal of a·∂f_i/∂x_i + b·∂f_i/∂v_i (for a Jacobi preconditioner;
        a spring's block is the same at both ends)."""
        self.walk(state, "diagonal", state.v, a, b)
        for i in range(state.n):
            if state.is_alive(i):
                out[i] += self.gather(state, i)

    # -- precomputed blocks of the Newton step's matrix (implicit solvers) --------------
    def make_blocks(self, arena) -> None:
        """Make the per-spring blocks (an implicit solver calls this before the arena is finalised)."""
        if self.block is None:
            self.block = arena.vector(4, self.real, self.count)

    @ti.func
    def prepare_blocks(self, state, h, u: ti.template()):
        """At x now: every spring's block (e, β) of K = −h² ∂f_a/∂x_a − h ∂f_a/∂v_a (module
        docstring) into its incoming slot, zero where an end is dead or the ends coincide; and
        the walk's shares of ∂f/∂x u (read by `gather`, as `apply_jacobian(u, ·, 1, 0)`)."""
        for i in range(state.n):
            total = ti.Vector.zero(state.real, 3)
            for k in range(self.out_offsets[i], self.out_offsets[i + 1]):
                j = self.other[k]
                c = ti.Vector.zero(state.real, 3)
                blk = ti.Vector.zero(state.real, 4)
                if state.is_alive(i) and state.is_alive(j):
                    l = state.x[i] - state.x[j]
                    length = l.norm()
                    if length > 0:
                        ks = self.param("ks", k)
                        w = 1 / length
                        stretch = ti.max(1 - self.param("rest", k) * w, 0.0)  # compressed: 0
                        d = l * w
                        du = u[i] - u[j]
                        along = d.dot(du) * d
                        c = -ks * (along + stretch * (du - along))
                        e = ti.sqrt(ti.max(h * h * ks * (1 - stretch) + h * self.param("kd", k), 0.0)) * d
                        blk = ti.Vector([e[0], e[1], e[2], h * h * ks * stretch])
                total += c
                m = self.incoming_slot[k]
                self.incoming[m] = -c
                self.block[m] = blk
            self.own[i] = total

    @ti.func
    def block_apply(self, m, du):
        """K du for incoming slot m's block, du a 3- or 4-vector (a 4th lane stays 0)."""
        blk = self.block[m]
        t = blk[0] * du[0] + blk[1] * du[1] + blk[2] * du[2]
        c = blk[3] * du
        for a in ti.static(range(3)):
            c[a] += t * blk[a]
        return c

    @ti.func
    def block_diagonal(self, i):
        """Σ over particle i's springs (both ends) of their blocks K = β I + e eᵀ, a 3×3 matrix:
        the springs' share of A's diagonal block D_i (its diagonal, β + e_c² per coordinate c,
        is the Jacobi preconditioner's share)."""
        total = ti.Matrix.zero(self.real, 3, 3)
        for m in range(self.in_offsets[i], self.in_offsets[i + 1]):
            total += self.block_matrix(m)
        for k in range(self.out_offsets[i], self.out_offsets[i + 1]):
            total += self.block_matrix(self.incoming_slot[k])
        return total

    @ti.func
    def block_matrix(self, m):
        """Incoming slot m's block K = β I + e eᵀ as a 3×3 matrix."""
        blk = self.block[m]
        e = narrow(blk)
        return e.outer_product(e) + blk[3] * ti.Matrix.identity(self.real, 3)

    @ti.func
    def lower_sum(self, i, u: ti.template()):
        """Σ K u_j over particle i's springs to lower slots j < i (u 4-vectors): for a forward
        Gauss–Seidel sweep, where every j < i already has its new u_j."""
        total = ti.Vector.zero(self.real, 4)
        for m in range(self.in_offsets[i], self.in_offsets[i + 1]):
            total += self.block_apply(m, u[self.lower[m]])
        return total

    @ti.func
    def upper_sum(self, i, u: ti.template()):
        """Σ K u_j over particle i's springs to higher slots j > i (u 4-vectors): for a backward
        Gauss–Seidel sweep, where every j > i already has its new u_j. Summed from i's last slot
        down: a cloth lists i's spring to i + 1 first, and u_{i+1}, written just before, is the
        sweep's critical path, so it is added last (6 % of a sweep on a 64 × 64 cloth)."""
        total = ti.Vector.zero(self.real, 4)
        start, end = self.out_offsets[i], self.out_offsets[i + 1]
        for r in range(end - start):
            k = end - 1 - r
            total += self.block_apply(self.incoming_slot[k], u[self.other[k]])
        return total

    @ti.func
    def block_walk(self, state, u: ti.template()):
        """The parallel path's product: for each particle b, its springs to lower slots a:
        c = K (u_b − u_a), b's sum into own, −c (a's share) into incoming at the slot; read by
        `block_gather` (ΣK u at every particle: the springs' part of A u)."""
        for j in range(state.n):
            total = ti.Vector.zero(state.real, 3)
            for m in range(self.in_offsets[j], self.in_offsets[j + 1]):
                c = narrow(self.block_apply(m, u[j] - u[self.lower[m]]))
                total += c
                self.incoming[m] = -c
            self.own[j] = total

    @ti.func
    def block_gather(self, i):
        """Particle i's share of the last `block_walk`: as the higher end, then as the lower one."""
        f = self.own[i]
        for k in range(self.out_offsets[i], self.out_offsets[i + 1]):
            f += self.incoming[self.incoming_slot[k]]
        return f

    @ti.func
    def block_sweep(self, j, pj, p: ti.template(), q: ti.template()):
        """The serial path's product at particle j's turn in a loop over the slots in order:
        for j's springs to lower slots i (already visited, p[i] final), c = K (p_j − p_i),
        q[i] −= c; returns (Σc, Σ (p_j − p_i)·c): j's share so far and the springs' part of p·Ap."""
        qj = ti.Vector.zero(self.real, 4)
        pq = ti.cast(0, self.real)
        for m in range(self.in_offsets[j], self.in_offsets[j + 1]):
            i = self.lower[m]
            du = pj - p[i]
            c = self.block_apply(m, du)
            qj += c
            q[i] -= c
            pq += du.dot(c)
        return qj, pq

    @ti.func
    def potential(self, state, total: ti.template(), k):
        """total[k] += Σ over springs with both ends alive of U = ½ k_s (|x_a − x_b| − r)² [J]
        (one walk over the slots by first end, each spring once)."""
        for i in range(state.n):
            for s in range(self.out_offsets[i], self.out_offsets[i + 1]):
                j = self.other[s]
                if state.is_alive(i) and state.is_alive(j):
                    stretch = (state.x[i] - state.x[j]).norm() - self.param("rest", s)
                    total[k] += ti.cast(0.5 * self.param("ks", s) * stretch * stretch, ti.f64)
