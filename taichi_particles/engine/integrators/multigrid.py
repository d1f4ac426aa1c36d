"""Smoothed-aggregation multigrid: the preconditioner `cg_preconditioner = "multigrid"` of
implicit Euler (implicit_euler.py), one V-cycle per CG iteration.

Why: with Gauss–Seidel, CG's iterations grow with the grid and with h·ω_max; a multigrid
cycle removes the smooth error that Gauss–Seidel leaves, on coarser and coarser copies of the
cloth, so the count stays nearly flat (docs/experiments/multigrid_model.py modelled it first).

The hierarchy (after Vaněk, Mandel & Brezina, 1996):

- level 0 is the system A Δv = b itself, by 3×3 blocks (its springs' blocks, implicit_euler.py);
- aggregates: groups of neighbouring particles, chosen greedily along each particle's
  shortest springs (a node whose neighbours are all unassigned takes them; the rest join a
  neighbouring group), then along every coupling on the coarse levels;
- prolongation P = (I − ω D⁻¹ A₀) T: T copies an aggregate's value to its members
  (identity blocks), smoothed once by damped Jacobi (ω: OMEGA), so P interpolates smooth
  motion between aggregates instead of copying it in steps;
- the coarse matrix A₁ = Pᵀ A₀ P (Galerkin), and so on down to at most COARSEST nodes, whose
  matrix is inverted densely.

A V-cycle z = B r on level l: a forward block Gauss–Seidel sweep from 0 (y = (D + L)⁻¹ r),
its residual r − A y restricted by Pᵀ, the cycle on level l + 1, its result prolonged by P and
added, a backward sweep. B is symmetric positive definite, so CG can use it. What it buys
(iterations a step against Gauss–Seidel's): docs/bench/notes.md and `bench implicit`.

What is built when: the patterns (aggregates, which blocks of P and A_l exist) come from the
springs alone, when the solver binds (numpy), and size the fields; the numbers come from the
first step's matrix, once, in numpy, at the first `advance` (`build`). The hierarchy is then
kept: the fine level's sweeps always use the current blocks, and the coarse levels only have
to be close to the current matrix for B to precondition it (a lagged preconditioner; CG
still converges to the tolerance whatever B is, as long as it is positive definite).
`Simulation.reset` keeps it too; a new step length rebuilds it (implicit_euler.py
`before_advance`). It is the one matrix the engine assembles on the host, once
per simulation; the CG iterations and V-cycles run in Taichi (serially: the sweeps run in slot
order).
"""
import numpy as np
import scipy.sparse as sp
import taichi as ti

from ..lanes import narrow, widen

COARSEST = 48
"""the coarsest level has at most this many nodes (a dense inverse of 3 × COARSEST rows)"""
OMEGA = 0.8
"""the prolongation smoother's damping (4/3 over ρ(D⁻¹A), ρ ≤ 2 for springs, would be 2/3;
the measured best: docs/bench/notes.md)"""
NEAR = 1.05
"""level 0's aggregates follow the springs within this factor of a particle's shortest one"""


def aggregate(graph: sp.csr_matrix, active: np.ndarray) -> np.ndarray:
    """Greedy aggregation of a symmetric graph (csr, no self loops) over its `active` nodes:
    each active node gets an aggregate number 0 … k−1, the others −1."""
    n = graph.shape[0]
    agg = np.full(n, -1)
    count = 0
    near = [graph.indices[graph.indptr[i]:graph.indptr[i + 1]] for i in range(n)]
    near = [nb[active[nb]] for nb in near]
    for i in np.flatnonzero(active):  # a node and its whole neighbourhood, if all unassigned
        if agg[i] < 0 and np.all(agg[near[i]] < 0):
            agg[i] = count
            agg[near[i]] = count
            count += 1
    for i in np.flatnonzero(active):  # leftovers join a neighbouring aggregate
        if agg[i] < 0:
            taken = agg[near[i]]
            taken = taken[taken >= 0]
            if len(taken):
                agg[i] = taken[0]
    for i in np.flatnonzero(active & (agg < 0)):  # isolated nodes: their own
        agg[i] = count
        count += 1
    return agg


def pattern(rows: np.ndarray, cols: np.ndarray, shape) -> sp.csr_matrix:
    """A 0/1 csr pattern with ones at (rows, cols)."""
    m = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=shape)
    m.data[:] = 1.0
    return m


def symbolic(n: int, pairs: np.ndarray, rest: np.ndarray, free: np.ndarray) -> list[dict]:
    """The hierarchy's patterns from the springs (pairs (S, 2), rest lengths (S,)) of n particles,
    `free` (n,) the ones that take part in the solve: per transfer l → l + 1, the aggregate of
    each node `agg`, P's pattern `p` (N_l × N_{l+1}) and the next level's matrix pattern `a`."""
    a, b = pairs[:, 0], pairs[:, 1]
    both = free[a] & free[b]
    shortest = np.full(n, np.inf)
    np.minimum.at(shortest, a[both], rest[both])
    np.minimum.at(shortest, b[both], rest[both])
    near = both & (rest <= NEAR * np.minimum(shortest[a], shortest[b]))
    ring = pattern(np.r_[a[near], b[near]], np.r_[b[near], a[near]], (n, n))
    coupled = pattern(np.r_[a[both], b[both], np.arange(n)], np.r_[b[both], a[both], np.arange(n)], (n, n))
    levels, active = [], free.copy()
    while active.sum() > COARSEST:
        agg = aggregate(ring, active)
        count = agg.max() + 1
        if count >= active.sum():
            break  # nothing coarsens (no springs): no level to add
        members = np.flatnonzero(agg >= 0)
        t = pattern(members, agg[members], (len(agg), count))
        p = (sp.diags(active.astype(float)) @ coupled @ t).tocsr()
        p.data[:] = 1.0
        coarse = (p.T @ coupled @ p).tocsr()
        coarse.data[:] = 1.0
        levels.append({"agg": agg, "p": p, "a": coarse})
        ring = coarse.copy()
        ring.setdiag(0)
        ring.eliminate_zeros()
        coupled, active = coarse, np.ones(count, bool)
    if levels and levels[-1]["a"].shape[0] > 4 * COARSEST:
        return []  # it stopped coarsening early: too big to invert densely, so no hierarchy
    return levels


def expand(m: sp.csr_matrix) -> sp.csr_matrix:
    """A 0/1 block pattern as the 3×3-expanded scalar pattern (N × M → 3N × 3M)."""
    return sp.kron(m, np.ones((3, 3)), format="csr")


def blocks_of(matrix: sp.csr_matrix, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """The 3×3 blocks (len, 3, 3) of a 3N × 3M scalar matrix at block positions (rows, cols)."""
    out = np.empty((len(rows), 3, 3))
    for r in range(3):
        for c in range(3):
            out[:, r, c] = np.asarray(matrix[3 * rows + r, 3 * cols + c]).ravel()
    return out


def block_matrix(rows: np.ndarray, cols: np.ndarray, blocks: np.ndarray, shape) -> sp.csr_matrix:
    """The 3N × 3M scalar csr matrix with 3×3 `blocks` at block positions (rows, cols), summed."""
    r = (3 * rows[:, None, None] + np.arange(3)[None, :, None]).repeat(3, axis=2)
    c = (3 * cols[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1)
    return sp.csr_matrix((blocks.ravel(), (r.ravel(), c.ravel())), shape=(3 * shape[0], 3 * shape[1]))


def block_pattern(matrix: sp.csr_matrix):
    """(rows, cols), sorted, of the nonzero 3×3 blocks of a 3N × 3M scalar matrix."""
    n, m = matrix.shape[0] // 3, matrix.shape[1] // 3
    collapse = sp.kron(sp.eye(n), np.ones((1, 3)), format="csr")
    blocks = (collapse @ abs(matrix) @ sp.kron(sp.eye(m), np.ones((3, 1)), format="csr")).tocoo()
    nonzero = blocks.data > 0
    rows, cols = blocks.row[nonzero], blocks.col[nonzero]
    order = np.lexsort((cols, rows))
    return rows[order], cols[order]


def padded(values: np.ndarray, length: int) -> np.ndarray:
    """values, padded with zeros to `length` rows (a field sized for the pattern's bound)."""
    out = np.zeros((length,) + values.shape[1:], values.dtype)
    out[:len(values)] = values
    return out


def fine_matrix(n: int, d_blocks: np.ndarray, springs) -> sp.csr_matrix:
    """Level 0's matrix (3n × 3n csr) from the diagonal blocks D_i (n, 3, 3) and each spring
    force's blocks K = β I + e eᵀ (forces/springs.py `prepare_blocks`): A_ii = D_i, A_ij = −K."""
    rows, cols, blocks = [np.arange(n)], [np.arange(n)], [np.asarray(d_blocks, np.float64)]
    for force in springs:
        block = force.block.to_numpy().astype(np.float64)  # per incoming slot: e (3), β
        higher = np.repeat(np.arange(n), np.diff(force.adjacency["in_offsets"]))
        lower = force.adjacency["lower"]
        e = block[:, :3]
        k = e[:, :, None] * e[:, None, :] + block[:, 3, None, None] * np.eye(3)
        rows += [higher, lower]
        cols += [lower, higher]
        blocks += [-k, -k]
    return block_matrix(np.concatenate(rows), np.concatenate(cols), np.concatenate(blocks), (n, n))


@ti.data_oriented
class Multigrid:
    """The hierarchy's fields and the V-cycle (module docstring). `levels` from `symbolic`."""

    def __init__(self, levels: list[dict], n: int, real, arena):
        self.n, self.real, self.depth = n, real, len(levels)
        self.sizes = [n] + [lv["a"].shape[0] for lv in levels]
        """nodes per level: 0 the particles, depth the coarsest"""
        self.patterns = levels
        self.ready = False
        """whether `build` has filled in the numbers"""
        self.p_offsets, self.p_cols, self.p_blocks = [], [], []
        for lv in levels:  # P of each transfer, rows by fine node
            p = lv["p"]
            self.p_offsets.append(arena.scalar(ti.i32, p.shape[0] + 1))
            self.p_cols.append(arena.scalar(ti.i32, max(p.nnz, 1)))
            self.p_blocks.append(arena.matrix(3, 3, real, max(p.nnz, 1)))
        self.a_offsets, self.a_diagonal, self.a_cols, self.a_blocks, self.d_inverse = ([None] for _ in range(5))
        self.r, self.e = [None], [None]
        for lv in levels[:-1]:  # coarse levels 1 … depth − 1 sweep with their matrices
            a = lv["a"]
            self.a_offsets.append(arena.scalar(ti.i32, a.shape[0] + 1))
            self.a_diagonal.append(arena.scalar(ti.i32, a.shape[0]))
            """where each row's diagonal block is (rows sorted by column: before it L, after it U)"""
            self.a_cols.append(arena.scalar(ti.i32, a.nnz))
            self.a_blocks.append(arena.matrix(3, 3, real, a.nnz))
            self.d_inverse.append(arena.matrix(3, 3, real, a.shape[0]))
        for size in self.sizes[1:]:
            self.r.append(arena.vector(3, real, size))
            self.e.append(arena.vector(3, real, size))
        self.dense = arena.scalar(real, (3 * self.sizes[-1], 3 * self.sizes[-1])) if levels else None
        """the coarsest matrix's inverse"""
        self.seconds = 0.0
        """how long the last build took [s] (implicit_euler.py `build_multigrid`)"""
        self.h = None
        """the step [s] of the matrix it was built from"""
        self.numpy_real = np.float32 if real == ti.f32 else np.float64

    def build(self, fine: sp.csr_matrix, d_inverse: np.ndarray) -> None:
        """The numbers, from the first step's matrix `fine` (3n × 3n csr; the rows of particles
        that do not take part have a zero diagonal block) and its diagonal blocks' inverses
        (n, 3, 3; zero for those particles)."""
        matrix, inverse = fine, block_matrix(np.arange(self.n), np.arange(self.n), d_inverse, (self.n, self.n))
        for l, lv in enumerate(self.patterns):
            agg = lv["agg"]
            members = np.flatnonzero(agg >= 0)
            t = block_matrix(members, agg[members], np.broadcast_to(np.eye(3), (len(members), 3, 3)),
                             (len(agg), lv["a"].shape[0]))
            p = (t - OMEGA * (inverse @ (matrix @ t))).multiply(expand(lv["p"])).tocsr()
            rows, cols = lv["p"].nonzero()
            order = np.lexsort((cols, rows))
            rows, cols = rows[order], cols[order]
            kept = blocks_of(p, rows, cols)
            self.p_offsets[l].from_numpy(np.searchsorted(rows, np.arange(len(agg) + 1)).astype(np.int32))
            self.p_blocks[l].from_numpy(padded(kept, self.p_blocks[l].shape[0]).astype(self.numpy_real))
            self.p_cols[l].from_numpy(padded(cols, self.p_cols[l].shape[0]).astype(np.int32))
            matrix = (p.T @ matrix @ p).tocsr()
            size = matrix.shape[0] // 3
            if l + 1 < self.depth:
                rows, cols = block_pattern(matrix)
                diagonal = blocks_of(matrix, np.arange(size), np.arange(size))
                d_inv = np.linalg.inv(diagonal)
                self.a_offsets[l + 1].from_numpy(np.searchsorted(rows, np.arange(size + 1)).astype(np.int32))
                self.a_diagonal[l + 1].from_numpy(np.flatnonzero(rows == cols).astype(np.int32))
                self.a_cols[l + 1].from_numpy(padded(cols, self.a_cols[l + 1].shape[0]).astype(np.int32))
                self.a_blocks[l + 1].from_numpy(padded(blocks_of(matrix, rows, cols), self.a_blocks[l + 1].shape[0]).astype(self.numpy_real))
                self.d_inverse[l + 1].from_numpy(d_inv.astype(self.numpy_real))
                inverse = block_matrix(np.arange(size), np.arange(size), d_inv, (size, size))
        if self.depth:
            self.dense.from_numpy(np.linalg.inv(matrix.toarray()).astype(self.numpy_real))
        self.ready = True

    # -- the V-cycle (serial loops: call it inside a serialized loop) ------------------
    @ti.func
    def cycle(self, solver, n):
        """z = B r on the particles 0 … n − 1 (solver.r4 → solver.z4, 4-vectors); returns r·z."""
        for i in range(n):  # forward sweep from 0: y = (D + L)⁻¹ r
            solver.z4[i] = solver.solve_lower(i, solver.r4[i], solver.z4)
        if ti.static(self.depth > 0):
            for I in range(self.sizes[1]):
                self.r[1][I] = ti.Vector.zero(self.real, 3)
            for i in range(n):  # r − A y = −U y (A y's lower part is r), restricted by Pᵀ
                above = ti.Vector.zero(self.real, 4)
                for force in ti.static(solver.linear):
                    above += force.upper_sum(i, solver.z4)
                self.restrict(0, i, narrow(above))
            self.coarse_cycle()
            for i in range(n):  # y += P e
                solver.z4[i] += widen(self.prolonged(0, i))
        rz = ti.cast(0, self.real)
        for k in range(n):  # backward sweep: y_i = D_i⁻¹ (r_i + Σ_{j≠i} K y_j), from the top
            i = n - 1 - k
            total = solver.r4[i]
            for force in ti.static(solver.linear):
                total += force.lower_sum(i, solver.z4) + force.upper_sum(i, solver.z4)
            z = solver.block_apply(solver.dinverse, i, total)
            solver.z4[i] = z
            rz += solver.r4[i].dot(z)
        return rz

    @ti.func
    def restrict(self, l: ti.template(), i, res):
        """Node i of level l adds its residual to level l + 1's right side: r_{l+1} += P_iᵀ res."""
        for k in range(self.p_offsets[l][i], self.p_offsets[l][i + 1]):
            self.r[l + 1][self.p_cols[l][k]] += self.p_blocks[l][k].transpose() @ res

    @ti.func
    def prolonged(self, l: ti.template(), i):
        """(P e_{l+1})_i: level l + 1's correction at node i of level l."""
        c = ti.Vector.zero(self.real, 3)
        for k in range(self.p_offsets[l][i], self.p_offsets[l][i + 1]):
            c += self.p_blocks[l][k] @ self.e[l + 1][self.p_cols[l][k]]
        return c

    @ti.func
    def row_product(self, l: ti.template(), I, first, last):
        """Σ A_IJ e_J over row I's blocks first … last − 1 on coarse level l."""
        total = ti.Vector.zero(self.real, 3)
        for k in range(first, last):
            total += self.a_blocks[l][k] @ self.e[l][self.a_cols[l][k]]
        return total

    @ti.func
    def coarse_cycle(self):
        """e = B r on levels 1 … depth: down (forward sweep, restrict), the dense solve, up
        (prolong, backward sweep)."""
        for l in ti.static(range(1, self.depth)):
            size = ti.static(self.sizes[l])
            for I in range(size):  # forward sweep from 0: only L (e above I is still 0)
                lower = self.row_product(l, I, self.a_offsets[l][I], self.a_diagonal[l][I])
                self.e[l][I] = self.d_inverse[l][I] @ (self.r[l][I] - lower)
            for K in range(self.sizes[l + 1]):
                self.r[l + 1][K] = ti.Vector.zero(self.real, 3)
            for I in range(size):  # the residual r − A e = −U e, restricted
                self.restrict(l, I, -self.row_product(l, I, self.a_diagonal[l][I] + 1, self.a_offsets[l][I + 1]))
        last = ti.static(self.depth)
        for I in range(self.sizes[last]):
            c = ti.Vector.zero(self.real, 3)
            for J in range(self.sizes[last]):
                for a in ti.static(range(3)):
                    for b in ti.static(range(3)):
                        c[a] += self.dense[3 * I + a, 3 * J + b] * self.r[last][J][b]
            self.e[last][I] = c
        for m in ti.static(range(1, self.depth)):
            l = ti.static(self.depth - m)
            size = ti.static(self.sizes[l])
            for I in range(size):
                self.e[l][I] += self.prolonged(l, I)
            for k in range(size):
                I = size - 1 - k
                d = self.a_diagonal[l][I]
                off = self.row_product(l, I, self.a_offsets[l][I], d) + self.row_product(l, I, d + 1, self.a_offsets[l][I + 1])
                self.e[l][I] = self.d_inverse[l][I] @ (self.r[l][I] - off)
