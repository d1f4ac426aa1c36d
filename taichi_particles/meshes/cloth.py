"""A rectangular cloth: an nx × ny grid of particles joined by springs.

Spring families (Provot's mass-spring cloth):
- structural: (i, j)–(i+1, j) and (i, j)–(i, j+1), count (nx−1)·ny + nx·(ny−1);
- shear: both diagonals of every cell, count 2·(nx−1)·(ny−1);
- bend: (i, j)–(i+2, j) and (i, j)–(i, j+2), count (nx−2)·ny + nx·(ny−2).

The grid hangs in the x–y plane: particle (i, j) has index j·nx + i and sits at
origin + (i·spacing, −j·spacing, 0), so row j = 0 is the top edge. Rest lengths
are the initial distances. With equal k and m on all families, the fastest
linearised mode of a large cloth is ω_max ≈ 3.12·√(k/m).
"""
from __future__ import annotations

import numpy as np

KINDS = ("structural", "shear", "bend")


def _pin_indices(pinned, nx: int, ny: int) -> list[int]:
    if pinned is None or pinned == "none":
        return []
    corners = {"top_corners": [0, nx - 1], "corners": [0, nx - 1, (ny - 1) * nx, ny * nx - 1]}
    if isinstance(pinned, str):
        if pinned == "top_row":
            return list(range(nx))
        if pinned not in corners:
            raise ValueError(f"pinned: unknown preset {pinned!r} (top_corners, top_row, corners, none, or indices)")
        return sorted(set(corners[pinned]))
    return sorted({int(k) for k in pinned})


def cloth_grid(nx: int, ny: int, spacing: float, ks: float, kd: float = 0.0, mass=1.0, pinned="top_corners",
               bend: bool = True, shear: bool = True, origin=(0.0, 0.0, 0.0), ks_shear: float | None = None,
               ks_bend: float | None = None) -> dict:
    """Particles and springs of a grid cloth, as numpy arrays.

    nx, ny ≥ 2 particles per row / column; spacing [m]; ks [N/m] and kd [N·s/m] per spring
    (ks_shear, ks_bend override ks for those families); mass [kg] per particle, scalar or (n,);
    pinned: "top_corners" (default), "top_row", "corners", "none" or a list of indices.

    Returns positions (n, 3) [m], mass (n,) [kg], pinned (list of indices), pairs (S, 2) int,
    ks (S,) [N/m], kd (S,) [N·s/m], rest (S,) [m], kind (S,) int index into KINDS, and
    counts {family: number of springs}; n = nx·ny.
    """
    if nx < 2 or ny < 2:
        raise ValueError("a cloth needs nx >= 2 and ny >= 2")
    if spacing <= 0:
        raise ValueError("spacing must be > 0")
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    index = j * nx + i
    positions = np.zeros((nx * ny, 3))
    positions[index.ravel(), 0] = i.ravel() * spacing
    positions[index.ravel(), 1] = -j.ravel() * spacing
    positions += np.asarray(origin, dtype=np.float64)

    families = {"structural": [(index[:, :-1], index[:, 1:]), (index[:-1, :], index[1:, :])]}
    if shear:
        families["shear"] = [(index[:-1, :-1], index[1:, 1:]), (index[:-1, 1:], index[1:, :-1])]
    if bend:
        families["bend"] = [(index[:, :-2], index[:, 2:]), (index[:-2, :], index[2:, :])]
    stiffness = {"structural": ks, "shear": ks if ks_shear is None else ks_shear, "bend": ks if ks_bend is None else ks_bend}
    pairs, k, kind, counts = [], [], [], {name: 0 for name in KINDS}
    for name, blocks in families.items():
        for a, b in blocks:
            p = np.stack([a.ravel(), b.ravel()], axis=1)
            pairs.append(p)
            k.append(np.full(len(p), float(stiffness[name])))
            kind.append(np.full(len(p), KINDS.index(name)))
            counts[name] += len(p)
    pairs = np.concatenate(pairs).astype(np.int64)
    masses = np.broadcast_to(np.asarray(mass, dtype=np.float64), (nx * ny,)).copy()
    rest = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
    return {"positions": positions, "mass": masses, "pinned": _pin_indices(pinned, nx, ny), "pairs": pairs,
            "ks": np.concatenate(k), "kd": np.full(len(pairs), float(kd)), "rest": rest,
            "kind": np.concatenate(kind), "counts": counts}


def add_cloth(scene, velocity=(0.0, 0.0, 0.0), **grid) -> dict:
    """Add a `cloth_grid(**grid)` to a Scene (one particle group and one spring set; rest
    lengths default to the initial distances). velocity: one 3-vector or (n, 3) [m/s].
    Returns the grid dict, with `offset`: the index of its first particle in the scene."""
    cloth = cloth_grid(**grid)
    offset = scene.particle_count
    masses = cloth["mass"]
    scene.add_particles(position=cloth["positions"].tolist(),
                        velocity=np.asarray(velocity, dtype=np.float64).tolist(),
                        mass=float(masses[0]) if np.all(masses == masses[0]) else masses.tolist(),
                        pinned=cloth["pinned"])
    ks = cloth["ks"]
    scene.add_springs(pairs=(cloth["pairs"] + offset).tolist(),
                      ks=float(ks[0]) if np.all(ks == ks[0]) else ks.tolist(), kd=float(cloth["kd"][0]))
    cloth["offset"] = offset
    return cloth
