"""Soft bodies: particles joined by springs throughout a volume.

Two kinds, both with tetrahedra for their surface:
- a lattice filling a box or a sphere (`lattice_body`): particles at the points
  c + spacing·(i, j, k) inside the shape, springs to the 26-neighbourhood (axis
  neighbours, face and body diagonals present in the body), and the lattice cut
  into tetrahedra the Kuhn way (6 per cube, along the cube's main diagonal, which
  neighbouring cubes agree on), keeping the tetrahedra whose 4 corners are inside;
- a closed triangle surface (`mesh_body`, an OBJ file) tetrahedralised by TetGen
  (Si 2015, through the `tetgen` package): springs along every tetrahedron edge.

The surface for rendering is the boundary of the tetrahedra: the faces used by
exactly one tetrahedron, counter-clockwise seen from outside. Springs rest at
their initial lengths.

For a box of a × b × c points the 26-neighbourhood has
(a−1)bc + a(b−1)c + ab(c−1) axis springs, 2[(a−1)(b−1)c + (a−1)b(c−1) + a(b−1)(c−1)]
face diagonals and 4(a−1)(b−1)(c−1) body diagonals; its surface has
4[(a−1)(b−1) + (b−1)(c−1) + (a−1)(c−1)] triangles.
"""
from __future__ import annotations

import itertools
import math

import numpy as np

from .topology import boundary_faces, orient_tets, signed_volumes, tet_edges

HALF_NEIGHBOURS = np.array([o for o in itertools.product((-1, 0, 1), repeat=3) if o > (0, 0, 0)])
"""the 13 lattice offsets (lexicographically positive) that reach each 26-neighbour pair once"""
CUBE_CORNERS = np.array(list(itertools.product((0, 1), repeat=3)))
"""corner (dx, dy, dz) of a unit cube; corner k has bits (dx, dy, dz) = k in binary"""
KUHN_TETS = np.array([[0, 1 << (2 - p[0]), (1 << (2 - p[0])) | (1 << (2 - p[1])), 7]
                      for p in itertools.permutations(range(3))])
"""the 6 Kuhn tetrahedra of a cube as corner numbers: 000 → one axis → two axes → 111"""
TIGHT = 1e-9
"""relative slack when deciding whether a lattice point is inside a shape"""


def box_lattice_shape(size, spacing: float) -> tuple[int, int, int]:
    """Points per axis of a box lattice: floor(size/spacing) + 1 each."""
    return tuple(int(math.floor(s / spacing * (1 + TIGHT))) + 1 for s in size)


def sphere_lattice_count(radius: float, spacing: float) -> int:
    """Lattice points p with |p| ≤ radius on the grid spacing·Z³ (a column sum, O((r/s)²))."""
    m = int(math.floor(radius / spacing * (1 + TIGHT)))
    r2 = (radius / spacing) ** 2 * (1 + TIGHT) ** 2
    i, j = np.meshgrid(np.arange(-m, m + 1), np.arange(-m, m + 1), indexing="ij")
    rest = r2 - i.astype(np.float64) ** 2 - j.astype(np.float64) ** 2
    inside = rest >= 0
    return int((2 * np.floor(np.sqrt(rest[inside])) + 1).sum())


def lattice_points(shape: str, spacing: float, size=None, radius=None) -> np.ndarray:
    """(n, 3) int64 lattice coordinates inside a box of `size` [m] or a sphere of `radius` [m],
    centred on the origin, ordered with the last axis fastest."""
    if shape == "box":
        counts = box_lattice_shape(size, spacing)
        ijk = np.stack(np.meshgrid(*(np.arange(c) for c in counts), indexing="ij"), axis=-1).reshape(-1, 3)
        return ijk * 2 - (np.array(counts) - 1)  # doubled coordinates: centred even for even counts
    m = int(math.floor(radius / spacing * (1 + TIGHT)))
    axis = np.arange(-m, m + 1)
    ijk = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    keep = (ijk.astype(np.float64) ** 2).sum(axis=1) <= (radius / spacing) ** 2 * (1 + TIGHT) ** 2
    return ijk[keep] * 2


def lattice_body(shape: str, center, spacing: float, size=None, radius=None) -> dict:
    """A lattice soft body. shape "box" (size (3,) [m]) or "sphere" (radius [m]); center [m];
    spacing [m]. Returns positions (n, 3), pairs (S, 2) (the 26-neighbourhood, rest = initial
    distance), tets (T, 4) positively oriented, triangles (F, 3) outward."""
    doubled = lattice_points(shape, spacing, size, radius)  # coordinates in units of spacing/2, all even or odd alike
    ijk = (doubled - doubled.min(axis=0)) // 2
    dims = ijk.max(axis=0) + 1
    grid = np.full(tuple(dims + 2), -1, dtype=np.int64)  # padded by one: neighbour lookups never wrap
    grid[tuple(ijk.T)] = np.arange(len(ijk))
    positions = np.asarray(center, dtype=np.float64) + doubled * (spacing / 2)

    def lookup(offset) -> np.ndarray:
        q = ijk + offset
        inside = np.all((q >= 0) & (q < dims + 1), axis=1)
        found = np.full(len(ijk), -1, dtype=np.int64)
        found[inside] = grid[tuple(q[inside].T)]
        return found

    pairs = []
    for offset in HALF_NEIGHBOURS:
        other = lookup(offset)
        has = other >= 0
        pairs.append(np.stack([np.nonzero(has)[0], other[has]], axis=1))
    pairs = np.concatenate(pairs).astype(np.int64)
    corners = np.stack([lookup(c) for c in CUBE_CORNERS], axis=1)  # (n, 8): the cube with this point as its lowest corner
    tets = corners[:, KUHN_TETS].reshape(-1, 4)
    tets = orient_tets(positions, tets[np.all(tets >= 0, axis=1)])
    return {"positions": positions, "pairs": pairs, "tets": tets, "triangles": boundary_faces(tets)}


def tet_body(points: np.ndarray, tets: np.ndarray) -> dict:
    """A soft body from a tetrahedral mesh: points no tetrahedron uses are dropped, tetrahedra
    oriented, springs along every edge. Returns positions, pairs, tets, triangles (as lattice_body)."""
    tets = np.asarray(tets, dtype=np.int64)
    used = np.unique(tets)
    remap = np.full(len(points), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    positions = np.asarray(points, dtype=np.float64)[used]
    tets = orient_tets(positions, remap[tets])
    tets = tets[np.abs(signed_volumes(positions, tets)) > 0]
    return {"positions": positions, "pairs": tet_edges(tets), "tets": tets, "triangles": boundary_faces(tets)}


def lumped_volumes(positions: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(n,) volume [m³] per particle: a quarter of each tetrahedron's volume to each corner."""
    share = np.repeat(signed_volumes(positions, tets) / 4, 4)
    return np.bincount(tets.ravel(), weights=share, minlength=len(positions))
