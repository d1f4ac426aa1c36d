"""A rectangular cloth: an nx × ny grid of particles joined by springs.

Spring families (Provot's mass-spring cloth):
- structural (scene key `stretch`): (i, j)–(i+1, j) and (i, j)–(i, j+1), count (nx−1)·ny + nx·(ny−1);
- shear: both diagonals of every cell, count 2·(nx−1)·(ny−1);
- bend: (i, j)–(i+2, j) and (i, j)–(i, j+2), count (nx−2)·ny + nx·(ny−2).

Particle (i, j) has index j·nx + i. In the plane "xy" the grid hangs: it sits at
origin + (i·spacing, −j·spacing, 0), so row j = 0 is the top edge; in the plane
"xz" it lies flat at origin + (i·spacing, 0, j·spacing). Rest lengths are the
initial distances. Each cell (i, j) is two triangles (a, c, b) and (b, c, d) with
a = (i, j), b = (i+1, j), c = (i, j+1), d = (i+1, j+1): counter-clockwise about the
front normal, +z for "xy" and +y for "xz". With equal k and m on all families, the
fastest linearised mode of a large cloth is ω_max ≈ 3.12·√(k/m).
"""
from __future__ import annotations

import numpy as np

KINDS = ("structural", "shear", "bend")
PIN_NAMES = ("top_corners", "top_edge", "corners", "none")
PLANES = ("xy", "xz")


def _pin_indices(pinned, nx: int, ny: int) -> list[int]:
    if pinned is None or pinned == "none":
        return []
    corners = {"top_corners": [0, nx - 1], "corners": [0, nx - 1, (ny - 1) * nx, ny * nx - 1]}
    if isinstance(pinned, str):
        if pinned == "top_edge":
            return list(range(nx))
        if pinned not in corners:
            raise ValueError(f"pinned: unknown preset {pinned!r} (top_corners, top_edge, corners, none, or indices)")
        return sorted(set(corners[pinned]))
    return sorted({int(k[1]) * nx + int(k[0]) if isinstance(k, (tuple, list)) else int(k) for k in pinned})


def grid_positions(nx: int, ny: int, spacing: float, origin=(0.0, 0.0, 0.0), plane: str = "xy") -> np.ndarray:
    """(nx·ny, 3) positions [m] of particle j·nx + i: origin + (i s, −j s, 0) for "xy", (i s, 0, j s) for "xz"."""
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    positions = np.zeros((nx * ny, 3))
    positions[:, 0] = i.ravel() * spacing
    if plane == "xy":
        positions[:, 1] = -j.ravel() * spacing
    elif plane == "xz":
        positions[:, 2] = j.ravel() * spacing
    else:
        raise ValueError(f"plane: {plane!r} is not one of {', '.join(PLANES)}")
    return positions + np.asarray(origin, dtype=np.float64)


def grid_pairs(nx: int, ny: int) -> dict[str, np.ndarray]:
    """{family: (S, 2) int64 index pairs} for the structural, shear and bend springs of an nx × ny grid."""
    index = np.arange(nx * ny).reshape(ny, nx)  # index[j, i] = j·nx + i
    blocks = {"structural": [(index[:, :-1], index[:, 1:]), (index[:-1, :], index[1:, :])],
              "shear": [(index[:-1, :-1], index[1:, 1:]), (index[:-1, 1:], index[1:, :-1])],
              "bend": [(index[:, :-2], index[:, 2:]), (index[:-2, :], index[2:, :])]}
    return {name: np.concatenate([np.stack([a.ravel(), b.ravel()], axis=1) for a, b in parts]).astype(np.int64)
            for name, parts in blocks.items()}


def grid_triangles(nx: int, ny: int) -> np.ndarray:
    """(2·(nx−1)·(ny−1), 3) triangles: (a, c, b) and (b, c, d) per cell, counter-clockwise about the front normal."""
    index = np.arange(nx * ny).reshape(ny, nx)
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, :-1].ravel(), index[1:, 1:].ravel()
    return np.concatenate([np.stack([a, c, b], axis=1), np.stack([b, c, d], axis=1)]).astype(np.int64)


def cloth_arrays(resolution, spacing: float, origin=(0.0, 0.0, 0.0), plane: str = "xy", mass: float = 1.0,
                 stretch=None, shear=None, bend=None, pinned="none") -> dict:
    """A `[[cloth]]` entry's particles, springs and triangles, as numpy arrays.

    resolution (nx, ny) ≥ 2 each; spacing [m]; origin [m]; plane "xy" or "xz"; mass [kg] per
    particle; stretch, shear, bend: (ks [N/m], kd [N·s/m]) or None to leave the family out;
    pinned: a name of PIN_NAMES or indices within the cloth.

    Returns positions (n, 3), mass (n,), pinned (n,) bool, pairs (S, 2), ks, kd, rest (S,),
    kind (S,) index into KINDS, triangles (T, 3), and for strain limiting limit_pairs (L, 2),
    limit_rest (L,): the structural and shear edges with their rest lengths [m].
    """
    nx, ny = (int(r) for r in resolution)
    if nx < 2 or ny < 2:
        raise ValueError("resolution: a cloth needs nx >= 2 and ny >= 2")
    positions = grid_positions(nx, ny, spacing, origin, plane)
    families = grid_pairs(nx, ny)
    chosen = {"structural": stretch, "shear": shear, "bend": bend}
    pairs, ks, kd, kind = [np.zeros((0, 2), np.int64)], [np.zeros(0)], [np.zeros(0)], [np.zeros(0, np.int64)]
    for name, spring in chosen.items():
        if spring is None:
            continue
        p = families[name]
        pairs.append(p)
        ks.append(np.full(len(p), float(spring[0])))
        kd.append(np.full(len(p), float(spring[1])))
        kind.append(np.full(len(p), KINDS.index(name)))
    pairs = np.concatenate(pairs)
    pinned_mask = np.zeros(nx * ny, dtype=bool)
    pinned_mask[_pin_indices(pinned, nx, ny)] = True
    limit_pairs = np.concatenate([families["structural"], families["shear"]])
    return {"positions": positions, "mass": np.full(nx * ny, float(mass)), "pinned": pinned_mask, "pairs": pairs,
            "ks": np.concatenate(ks), "kd": np.concatenate(kd), "rest": _distances(positions, pairs),
            "kind": np.concatenate(kind), "triangles": grid_triangles(nx, ny),
            "limit_pairs": limit_pairs, "limit_rest": _distances(positions, limit_pairs)}


def _distances(positions: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    return np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)


def cloth_grid(nx: int, ny: int, spacing: float, ks: float, kd: float = 0.0, mass=1.0, pinned="top_corners",
               bend: bool = True, shear: bool = True, origin=(0.0, 0.0, 0.0), ks_shear: float | None = None,
               ks_bend: float | None = None) -> dict:
    """Particles and springs of a grid cloth, as numpy arrays.

    nx, ny ≥ 2 particles per row / column; spacing [m]; ks [N/m] and kd [N·s/m] per spring
    (ks_shear, ks_bend override ks for those families); mass [kg] per particle, scalar or (n,);
    pinned: "top_corners" (default), "top_edge", "corners", "none" or a list of indices.

    Returns positions (n, 3) [m], mass (n,) [kg], pinned (list of indices), pairs (S, 2) int,
    ks (S,) [N/m], kd (S,) [N·s/m], rest (S,) [m], kind (S,) int index into KINDS,
    counts {family: number of springs} and triangles (T, 3); n = nx·ny.
    """
    if nx < 2 or ny < 2:
        raise ValueError("a cloth needs nx >= 2 and ny >= 2")
    if spacing <= 0:
        raise ValueError("spacing must be > 0")
    positions = grid_positions(nx, ny, spacing, origin)
    families = grid_pairs(nx, ny)
    used = [name for name, on in (("structural", True), ("shear", shear), ("bend", bend)) if on]
    stiffness = {"structural": ks, "shear": ks if ks_shear is None else ks_shear, "bend": ks if ks_bend is None else ks_bend}
    counts = {name: len(families[name]) if name in used else 0 for name in KINDS}
    pairs = np.concatenate([families[name] for name in used])
    k = [np.full(counts[name], float(stiffness[name])) for name in used]
    kind = [np.full(counts[name], KINDS.index(name)) for name in used]
    masses = np.broadcast_to(np.asarray(mass, dtype=np.float64), (nx * ny,)).copy()
    rest = _distances(positions, pairs)
    return {"positions": positions, "mass": masses, "pinned": _pin_indices(pinned, nx, ny), "pairs": pairs,
            "ks": np.concatenate(k), "kd": np.full(len(pairs), float(kd)), "rest": rest,
            "kind": np.concatenate(kind), "counts": counts, "triangles": grid_triangles(nx, ny)}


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
