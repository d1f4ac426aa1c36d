"""Index arithmetic shared by the mesh builders: tetrahedron orientation, edges and
boundary faces. Everything is vectorised numpy over (T, 4) or (F, 3) index arrays."""
from __future__ import annotations

import numpy as np

TET_FACES = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
"""the four faces (p, q, r) of a positively oriented tetrahedron (a, b, c, d), each
counter-clockwise seen from outside: (q − p)×(r − p) points away from the opposite vertex"""
TET_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])


def signed_volumes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(T,) signed volumes [m³] det[b−a, c−a, d−a]/6 of tetrahedra (T, 4) over points (n, 3)."""
    a, b, c, d = (points[tets[:, k]] for k in range(4))
    return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0


def orient_tets(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """The tetrahedra with vertices 2 and 3 swapped where needed, so every volume is > 0."""
    tets = np.array(tets, dtype=np.int64, copy=True)
    flip = signed_volumes(points, tets) < 0
    tets[flip, 2], tets[flip, 3] = tets[flip, 3], tets[flip, 2].copy()
    return tets


def row_keys(rows: np.ndarray) -> np.ndarray:
    """One int64 per row of small non-negative integers (k columns, values < 2**(63/k)),
    equal exactly for equal rows: np.unique on them is far faster than on rows."""
    k = rows.shape[1]
    base = int(rows.max()) + 1 if rows.size else 1
    if base ** k >= 2**63:
        raise OverflowError("indices too large to pack into one int64 key")
    keys = np.zeros(len(rows), dtype=np.int64)
    for c in range(k):
        keys = keys * base + rows[:, c]
    return keys


def unique_rows(rows: np.ndarray, return_index=False, return_inverse=False, return_counts=False):
    """What np.unique(rows, axis=0, ...) returns besides the unique rows (first index, inverse,
    counts, as asked), for rows of small non-negative integers, in the same (lexicographic) order,
    but far faster: on one int64 key per row (row_keys) when it fits, else on a few int64 words
    per row (a body of more than 2**21 particles: a face's key would not fit in one)."""
    rows = np.asarray(rows, dtype=np.int64)
    base = int(rows.max()) + 1 if rows.size else 1
    per = rows.shape[1]  # columns per int64 word: base**per < 2**63
    while per > 1 and base ** per >= 2**63:
        per -= 1
    words = [row_keys(rows[:, c:c + per]) for c in range(0, rows.shape[1], per)]
    return unique_words(words, return_index, return_inverse, return_counts)


def unique_words(words: list, return_index=False, return_inverse=False, return_counts=False):
    """unique_rows of the rows whose columns are the int64 arrays `words` (compared in order)."""
    if len(words) == 1:
        _, *out = np.unique(words[0], return_index=return_index, return_inverse=return_inverse,
                            return_counts=return_counts)
        return tuple(out)
    order = np.lexsort(words[::-1])  # stable; the first word sorts first
    new = np.zeros(len(order), dtype=bool)  # the first row of each run of equal rows
    new[:1] = True
    for w in words:
        sorted_w = w[order]
        new[1:] |= sorted_w[1:] != sorted_w[:-1]
    out = []
    if return_index:
        out.append(order[new])
    if return_inverse:
        inverse = np.empty(len(order), dtype=np.int64)
        inverse[order] = np.cumsum(new) - 1
        out.append(inverse)
    if return_counts:
        out.append(np.diff(np.append(np.nonzero(new)[0], len(order))))
    return tuple(out)


def tet_edges(tets: np.ndarray) -> np.ndarray:
    """(E, 2) unique edges (a < b) of tetrahedra (T, 4), sorted."""
    edges = np.sort(tets[:, TET_EDGES].reshape(-1, 2), axis=1)
    if len(edges) == 0:
        return np.zeros((0, 2), np.int64)
    first, = unique_rows(edges, return_index=True)
    return edges[first]


def boundary_faces(tets: np.ndarray) -> np.ndarray:
    """(F, 3) faces used by exactly one of the positively oriented tetrahedra (T, 4),
    counter-clockwise seen from outside (normal (b−a)×(c−a) points outward)."""
    if len(tets) == 0:
        return np.zeros((0, 3), np.int64)
    faces = tets[:, TET_FACES].reshape(-1, 3)
    inverse, counts = unique_rows(np.sort(faces, axis=1), return_inverse=True, return_counts=True)
    return faces[counts[inverse] == 1]


def enclosed_volume(points: np.ndarray, triangles: np.ndarray) -> float:
    """Volume [m³] a closed, outward-oriented surface encloses (divergence theorem):
    Σ a·(b×c)/6 over its triangles (a, b, c)."""
    a, b, c = (points[triangles[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->", a, np.cross(b, c)) / 6.0)
