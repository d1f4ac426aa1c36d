"""A numpy model of multigrid preconditioners for `bench implicit`'s cloth (not part of the package).

Question: would a multigrid preconditioner bring implicit Euler on the 64 × 64 benchmark cloth
(m = 0.1 kg, k = 1e5 N/m, h = 1/15 s, cg_tolerance 1e-2) to 5× symplectic Euler? The engine's
symmetric Gauss–Seidel PCG (Eisenstat's trick) costs about one product with A per iteration, so
another preconditioner wins only if its iterations × its cost per iteration (in those products)
is smaller.

The model steps the cloth by backward Euler with an exact sparse solve (float64), and at every
step counts the PCG iterations each preconditioner needs on that step's system
(M − h ∂f/∂v − h² ∂f/∂x) Δv = h (f0 + h ∂f/∂x v0), pinned rows as identity:

- sgs: symmetric block Gauss–Seidel, what the engine runs ("gauss_seidel");
- V a1, V a2: a V(1,1)-cycle of unsmoothed aggregation (greedy aggregates of a node and its
  spring neighbours, piecewise-constant prolongation, Galerkin coarse matrices, forward block
  Gauss–Seidel before and backward after, a dense solve below 16 nodes), the coarse correction
  scaled by 1 or 2;
- add: Gauss–Seidel plus the coarse correction added (additive two-level);
- SA: pyamg's smoothed aggregation (translations as near-null space), if pyamg is installed.

Cost per iteration, in products with A (block products counted): a V(1,1)-cycle is the
forward sweep with its residual (1), the backward sweep (1), the coarse levels (~0.1 here)
and CG's own A p (1), about 3.1–3.4; additive about 2.1.

    python docs/experiments/multigrid_model.py DIM MASS FRAMES_PER_SECOND_OF_H STEPS
    python docs/experiments/multigrid_model.py 64 0.1 15 30
"""
import sys

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from taichi_particles.scene.builders import cloth_grid


def system(cloth, x, v, h):
    """A (3n × 3n, csr) and b of one backward-Euler step at positions x, velocities v (n, 3)."""
    pairs, ks, kd, rest, mass = cloth["pairs"], cloth["ks"], cloth["kd"], cloth["rest"], cloth["mass"]
    n = len(x)
    free = np.ones(n, bool)
    free[cloth["pinned"]] = False
    a, b = pairs[:, 0], pairs[:, 1]
    d = x[a] - x[b]
    length = np.linalg.norm(d, axis=1)
    e = d / length[:, None]
    dv = v[a] - v[b]
    f = np.zeros((n, 3))
    f[:, 1] = -9.81 * mass
    spring = -(ks * (length - rest))[:, None] * e - (kd * np.einsum("ij,ij->i", dv, e))[:, None] * e
    np.add.at(f, a, spring)
    np.add.at(f, b, -spring)
    ee = np.einsum("si,sj->sij", e, e)
    tension = np.maximum(1 - rest / length, 0)[:, None, None]
    kx = ks[:, None, None] * (ee + tension * (np.eye(3) - ee))  # −∂f_a/∂x_a
    block = h * h * kx + h * kd[:, None, None] * ee
    rows, cols, vals = [], [], []
    for p, q, blocks in ((np.arange(n), np.arange(n), mass[:, None, None] * np.eye(3)),
                         (a, a, block), (b, b, block), (a, b, -block), (b, a, -block)):
        rows.append(np.repeat(3 * p[:, None] + np.arange(3), 3, axis=1).ravel())
        cols.append(np.tile(3 * q[:, None] + np.arange(3), (1, 3)).ravel())
        vals.append(blocks.ravel())
    A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * n, 3 * n))
    jv = np.zeros((n, 3))
    t = -np.einsum("sij,sj->si", kx, dv)
    np.add.at(jv, a, t)
    np.add.at(jv, b, -t)
    keep = np.repeat(free, 3).astype(float)
    A = (sp.diags(keep) @ A @ sp.diags(keep) + sp.diags(1 - keep)).tocsr()
    return A, (h * (f + h * jv)).ravel() * keep


def aggregate(graph):
    """Greedy aggregation of a node graph (csr): a node whose neighbours are all free takes them;
    leftovers join a neighbouring aggregate, or make their own."""
    n = graph.shape[0]
    agg = -np.ones(n, int)
    count = 0
    for sweep in range(3):
        for i in range(n):
            if agg[i] >= 0:
                continue
            near = graph.indices[graph.indptr[i]:graph.indptr[i + 1]]
            if sweep == 0 and np.all(agg[near] < 0):
                agg[i] = agg[near] = count
                count += 1
            elif sweep == 1 and np.any(agg[near] >= 0):
                agg[i] = agg[near][agg[near] >= 0][0]
            elif sweep == 2:
                agg[i] = count
                count += 1
    return agg, count


class Level:
    """One level: A, its block diagonal D, the triangular solves of D + L and D + U, P to the next."""

    def __init__(self, A):
        self.A = A.tocsr()
        n = A.shape[0] // 3
        self.D = sp.block_diag([A[3 * i:3 * i + 3, 3 * i:3 * i + 3].toarray() for i in range(n)], format="csr")
        lower = (sp.tril(A, -1) - sp.tril(self.D, -1)).tocsr()
        self.forward = spl.splu((self.D + lower).tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0)
        self.backward = spl.splu((self.D + lower.T).tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0)


def hierarchy(A, coarsest=16):
    levels = [Level(A)]
    while A.shape[0] // 3 > coarsest:
        n = A.shape[0] // 3
        spread = sp.kron(sp.eye(n), np.ones((1, 3)))
        graph = (spread @ (abs(A) > 0).astype(float) @ spread.T).tocsr()
        graph.setdiag(0)
        graph.eliminate_zeros()
        agg, count = aggregate(graph)
        P = sp.csr_matrix((np.ones(3 * n), (np.arange(3 * n), 3 * np.repeat(agg, 3) + np.tile(np.arange(3), n))),
                          shape=(3 * n, 3 * count))
        levels[-1].P = P
        A = (P.T @ A @ P).tocsr()
        levels.append(Level(A))
    levels[-1].cholesky = sla.cho_factor(A.toarray())
    return levels


def v_cycle(levels, k, r, scale):
    level = levels[k]
    if k == len(levels) - 1:
        return sla.cho_solve(level.cholesky, r)
    x = level.forward.solve(r)
    x += scale * (level.P @ v_cycle(levels, k + 1, level.P.T @ (r - level.A @ x), scale))
    return x + level.backward.solve(r - level.A @ x)


def pcg(A, b, precondition, tol=1e-2):
    """Iterations of PCG from 0 until r·z ≤ tol² r0·z0 (the engine's stopping rule)."""
    x, r = np.zeros_like(b), b.copy()
    z = precondition(r)
    p, rz = z.copy(), r @ z
    start, done = rz, 0
    while rz > tol * tol * start and done < 2000:
        q = A @ p
        alpha = rz / (p @ q)
        x += alpha * p
        r -= alpha * q
        z = precondition(r)
        rz, rz_old = r @ z, rz
        p = z + rz / rz_old * p
        done += 1
    return done


def main(dim, mass, per_second, steps):
    cloth = cloth_grid(dim, dim, 0.1, ks=1e5, kd=10.0, mass=mass, pinned="top_corners")
    h = 1 / per_second
    x, v = cloth["positions"].copy(), np.zeros_like(cloth["positions"])
    counts = {}
    for step in range(steps):
        A, b = system(cloth, x, v, h)
        levels = hierarchy(A)
        fine = levels[0]
        methods = {
            "sgs": lambda r: fine.backward.solve(fine.D @ fine.forward.solve(r)),
            "V a1": lambda r: v_cycle(levels, 0, r, 1.0),
            "V a2": lambda r: v_cycle(levels, 0, r, 2.0),
            "add": lambda r: methods["sgs"](r) + fine.P @ v_cycle(levels, 1, fine.P.T @ r, 2.0),
        }
        try:
            import pyamg
            near_null = np.kron(np.ones((len(x), 1)), np.eye(3))
            methods["SA"] = pyamg.smoothed_aggregation_solver(A, B=near_null, symmetry="symmetric",
                                                              max_coarse=50).aspreconditioner(cycle="V").matvec
        except ImportError:
            pass
        for name, method in methods.items():
            counts.setdefault(name, []).append(pcg(A, b, method))
        v = v + spl.spsolve(A.tocsc(), b).reshape(v.shape)
        x = x + h * v
        if step == 0:
            print("nodes per level", [level.A.shape[0] // 3 for level in levels])
    print(f"dim {dim}, m {mass} kg, h 1/{per_second} s, {steps} steps: PCG iterations per step, mean (most)")
    for name, its in counts.items():
        print(f"  {name}: {np.mean(its):.1f} ({max(its)})")


if __name__ == "__main__":
    main(int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]))
