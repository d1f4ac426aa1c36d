"""Static equilibrium of a spring network under gravity: Newton's method in numpy.

The converged reference of `bench implicit` and of the implicit-Euler sag test, written
apart from the engine (no Taichi). It minimises the potential energy

    E(x) = Σ_s ½ k_s (|x_a − x_b| − r_s)² − Σ_i m_i g·x_i

over the free particles (pinned ones stay where they are), so ∇E = −f (spring forces
f_a = −k_s (L − r) d, d = (x_a − x_b)/L, plus gravity). Each Newton step solves H p = −∇E
by conjugate gradients (matrix-free, numpy), with the spring Hessian blocks

    ∂²E/∂x_a² = k_s [d dᵀ + max(0, 1 − r/L) (I − d dᵀ)]

(the negative part of a compressed spring's transverse term dropped, which keeps H
positive semi-definite), then a backtracking line search on E. Works in any dimension:
positions (n, d), d = 2 for a planar sheet, 3 otherwise.
"""
import numpy as np


def _spring_terms(x, pairs, rest):
    l = x[pairs[:, 0]] - x[pairs[:, 1]]
    length = np.linalg.norm(l, axis=1)
    return l, length, l / length[:, None]


def _gather(pairs, per_spring, n):
    """Σ over springs of +per_spring at end a and −per_spring at end b, (n, d)."""
    out = np.zeros((n, per_spring.shape[1]))
    np.add.at(out, pairs[:, 0], per_spring)
    np.subtract.at(out, pairs[:, 1], per_spring)
    return out


def forces(x, mass, pairs, ks, rest, g) -> np.ndarray:
    """Spring + gravity force on every particle [N], (n, d)."""
    _, length, d = _spring_terms(x, pairs, rest)
    f_spring = -(ks * (length - rest))[:, None] * d
    return _gather(pairs, f_spring, len(x)) + mass[:, None] * np.asarray(g)[None, :]


def energy(x, mass, pairs, ks, rest, g) -> float:
    """Potential energy E [J] (spring + gravity, gravity's zero at the origin)."""
    _, length, _ = _spring_terms(x, pairs, rest)
    return float(0.5 * (ks * (length - rest) ** 2).sum() - (mass[:, None] * x * np.asarray(g)).sum())


def _hessian_product(x, pairs, ks, rest, free, u):
    _, length, d = _spring_terms(x, pairs, rest)
    transverse = np.clip(1.0 - rest / length, 0.0, None)
    du = u[pairs[:, 0]] - u[pairs[:, 1]]
    along = (du * d).sum(1)[:, None] * d
    per = ks[:, None] * (along + transverse[:, None] * (du - along))
    return _gather(pairs, per, len(x)) * free[:, None]


def _cg(apply, b, tol, max_iterations):
    x = np.zeros_like(b)
    r = b.copy()
    p = r.copy()
    rr = start = float((r * r).sum())
    for _ in range(max_iterations):
        if rr <= tol * tol * start:
            break
        q = apply(p)
        alpha = rr / float((p * q).sum())
        x += alpha * p
        r -= alpha * q
        rr, rr_old = float((r * r).sum()), rr
        p = r + (rr / rr_old) * p
    return x


def static_equilibrium(x0, mass, pinned, pairs, ks, rest, g, tol: float = 1e-9, max_newton: int = 60) -> dict:
    """Equilibrium positions of the network starting from x0 (n, d) [m].

    mass (n,) [kg]; pinned: indices that stay fixed; pairs (S, 2); ks (S,) [N/m]; rest (S,) [m];
    g (d,) [m/s²]. Stops when the largest force on a free particle is below
    tol × the largest weight, or when a step no longer moves x beyond rounding. Returns x (n, d) [m], residual (that largest force [N]),
    newton (steps taken)."""
    x = np.array(x0, dtype=np.float64)
    mass, ks, rest = (np.asarray(a, dtype=np.float64) for a in (mass, ks, rest))
    pairs = np.asarray(pairs, dtype=np.int64)
    free = np.ones(len(x), bool)
    free[list(pinned)] = False
    weight = float(np.abs(mass[:, None] * np.asarray(g)[None, :]).max())
    args = (mass, pairs, ks, rest, g)
    for step in range(max_newton + 1):
        f = forces(x, *args) * free[:, None]
        residual = float(np.abs(f).max())
        if residual <= tol * weight or step == max_newton:
            break
        p = _cg(lambda u: _hessian_product(x, pairs, ks, rest, free, u), f, 1e-12, 20 * x.size)
        e0, slope, alpha = energy(x, *args), -float((f * p).sum()), 1.0
        rounding = 1e-13 * (abs(e0) + float(np.abs(mass[:, None] * x * np.asarray(g)).sum()))
        while alpha > 1e-8 and energy(x + alpha * p, *args) > e0 + 1e-4 * alpha * slope + rounding:
            alpha *= 0.5
        x = x + alpha * p
        if np.abs(alpha * p).max() <= 4 * np.finfo(np.float64).eps * np.abs(x).max():
            break  # the step is below rounding: as converged as float64 allows
    return {"x": x, "residual": residual, "newton": step}
