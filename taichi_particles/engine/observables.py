"""Observables of molecular dynamics from positions, in numpy (plots and tests).

Radial distribution function: for N particles in volume V (number density ρ = N/V), the
pairs at distance r in [r, r + Δr) against the count an ideal gas would have there,

    g(r) = (2 / (N ρ)) · n_pairs(r) / (4π r² Δr)     (→ 1 in a liquid at large r)

Its first peak sits at the nearest-neighbour distance: a/√2 in an fcc crystal of edge a.
"""
import numpy as np


def pair_distances(x: np.ndarray, box: np.ndarray | None = None) -> np.ndarray:
    """Distances [m] of every pair i < j of positions x (N, 3), by minimum image in a periodic
    box of edges `box` (3,) [m] (None or inf: open)."""
    d = x[:, None, :] - x[None, :, :]
    if box is not None:
        box = np.asarray(box, dtype=np.float64)
        finite = np.isfinite(box)
        d[..., finite] -= box[finite] * np.round(d[..., finite] / box[finite])
    i, j = np.triu_indices(len(x), 1)
    return np.sqrt((d[i, j] ** 2).sum(-1))


def radial_distribution(x: np.ndarray, box: np.ndarray, bins: int = 100, r_max: float | None = None):
    """(r (bins,) bin centres [m], g(r) (bins,)) of positions x (N, 3) in a periodic box of
    edges `box` (3,) [m], up to r_max (default half the shortest edge)."""
    box = np.asarray(box, dtype=np.float64)
    r_max = float(box.min() / 2 if r_max is None else r_max)
    n = len(x)
    counts, edges = np.histogram(pair_distances(x, box), bins=bins, range=(0.0, r_max))
    shell = 4.0 / 3.0 * np.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
    density = n / float(np.prod(box))
    return 0.5 * (edges[1:] + edges[:-1]), 2.0 * counts / (n * density * shell)
