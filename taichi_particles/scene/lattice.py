"""Crystal lattices and thermal velocities for molecular-dynamics starts (numpy only).

A lattice is `cells = [nx, ny, nz]` cubic unit cells of edge a [m], each holding the basis
of its type (fractions of a):

    sc   1 atom:  (0, 0, 0)                                   number density 1/a³
    bcc  2 atoms: (0, 0, 0), (½, ½, ½)                        2/a³
    fcc  4 atoms: (0, 0, 0), (½, ½, 0), (½, 0, ½), (0, ½, ½)   4/a³

so `density` ρ (atoms per unit volume) gives a = (basis / ρ)^(1/3). LAMMPS's "in.lj" is
fcc at ρ = 0.8442 (a = 1.6796 σ). An fcc crystal's nearest neighbours are at a/√2.

Thermal velocities (Maxwell–Boltzmann): each component drawn from N(0, k_B T / m), the
centre-of-mass velocity removed, then all scaled so the temperature is exactly T, where

    T = Σ m |v|² / (k_B (3N − 3))        (3N − 3: the degrees of freedom left after the momentum)
"""
from __future__ import annotations

import numpy as np

BASES = {
    "sc": np.array([[0.0, 0.0, 0.0]]),
    "bcc": np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]]),
    "fcc": np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]]),
}
"""atoms of each unit cell, in fractions of the cell edge"""


def lattice_spacing(kind: str, density: float | None, spacing: float | None) -> float:
    """The cell edge a [m]: `spacing` itself, or (basis / density)^(1/3)."""
    if spacing is not None:
        return float(spacing)
    return float((len(BASES[kind]) / density) ** (1.0 / 3.0))


def lattice_positions(kind: str, a: float, cells, origin) -> np.ndarray:
    """Positions (N, 3) [m] of `cells` = (nx, ny, nz) unit cells of edge a from `origin`, cell by cell
    (x fastest), the basis in order within each cell."""
    nx, ny, nz = (int(c) for c in cells)
    grid = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), axis=-1)
    corners = grid.transpose(2, 1, 0, 3).reshape(-1, 3).astype(np.float64)  # x fastest
    points = (corners[:, None, :] + BASES[kind][None, :, :]).reshape(-1, 3)
    return np.asarray(origin, dtype=np.float64) + a * points


def thermal_velocities(mass: np.ndarray, temperature: float, boltzmann: float, rng) -> np.ndarray:
    """Velocities (N, 3) [m/s] at exactly `temperature` [K] with zero total momentum (see the
    module docstring); mass (N,) [kg]. One particle has no thermal motion left: zeros."""
    n = len(mass)
    if n < 2 or temperature == 0:
        return np.zeros((n, 3))
    v = rng.standard_normal((n, 3)) * np.sqrt(boltzmann * temperature / mass)[:, None]
    v -= (mass[:, None] * v).sum(axis=0) / mass.sum()
    now = (mass[:, None] * v * v).sum() / (boltzmann * (3 * n - 3))
    return v * np.sqrt(temperature / now)


def kinetic_temperature(mass: np.ndarray, v: np.ndarray, boltzmann: float = 1.0) -> float:
    """T = Σ m |v|² / (k_B (3N − 3)) [K] of velocities v (N, 3) [m/s], mass (N,) [kg]."""
    n = len(mass)
    return float((mass[:, None] * v * v).sum() / (boltzmann * max(3 * n - 3, 1)))
