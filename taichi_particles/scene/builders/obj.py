"""Triangle surfaces from OBJ files (read with trimesh) and their tetrahedralisation (TetGen)."""
from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[3]
"""the repository root (its `assets/` folder holds the project's meshes)"""


def resolve_mesh_path(path: str) -> Path:
    """An existing file for `path`: absolute, relative to the working directory, or to the
    repository root (scene files' own folder is tried by the loader). ValueError if none."""
    candidates = [Path(path)] if Path(path).is_absolute() else list(dict.fromkeys([Path.cwd() / path, REPO_ROOT / path]))
    for candidate in candidates:
        if candidate.is_file():
            return candidate.resolve()
    tried = ", ".join(str(c) for c in candidates)
    raise ValueError(f"mesh: no such file {path!r} (tried {tried})")


def load_obj(path) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) float64, faces (F, 3) int64) of a closed triangle surface in an OBJ file.
    ValueError (message starting "mesh: ") when it is unreadable, empty or not closed."""
    import trimesh

    try:
        mesh = trimesh.load(str(path), file_type="obj", force="mesh", process=True)
    except Exception as err:  # trimesh raises many kinds for a bad file
        raise ValueError(f"mesh: cannot read {Path(path).name} as OBJ ({type(err).__name__}: {err})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"mesh: {Path(path).name} holds no triangles")
    if not mesh.is_watertight:
        raise ValueError(f"mesh: {Path(path).name} is not a closed surface (it has open edges); "
                         "a soft body needs a watertight mesh")
    return np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)


@functools.lru_cache(maxsize=16)
def _tetrahedralised(path: str, mtime_ns: int, center: tuple, scale: float, max_volume: float | None):
    vertices, faces = load_obj(path)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    placed = np.asarray(center) + (vertices - (lo + hi) / 2) * scale
    points, tets = tetrahedralize(placed, faces, max_volume)
    points.setflags(write=False)
    tets.setflags(write=False)
    return points, tets


VOLUME_TRIES = 4
"""TetGen runs for a max_volume: its refinement leaves a rare tetrahedron a few per cent above the
bound, and then it runs again with the bound lowered by as much"""


def tetrahedralize(vertices: np.ndarray, faces: np.ndarray, max_volume: float | None = None):
    """(points (n, 3), tets (T, 4)) filling the closed surface: TetGen with quality
    refinement (radius-edge ratio ≤ 1.5) and, if given, no tetrahedron above max_volume [m³]
    (TetGen's switch a with its fixed-volume flag; without the flag the bound is ignored)."""
    from .topology import signed_volumes

    bound = None if max_volume is None else float(max_volume)
    for _ in range(VOLUME_TRIES):
        points, tets = _tetgen(vertices, faces, bound)
        if max_volume is None:
            break
        worst = float(np.abs(signed_volumes(points, tets)).max())
        if worst <= max_volume:
            break
        bound *= max_volume / worst
    return points, tets


def _tetgen(vertices: np.ndarray, faces: np.ndarray, max_volume: float | None):
    import tetgen

    try:
        generator = tetgen.TetGen(vertices, faces.astype(np.int32))
        # with a bound, no smoothing after the refinement: moving points would grow tetrahedra past it
        bounded = {} if max_volume is None else {"fixedvolume": True, "maxvolume": max_volume, "smooth_maxiter": 0}
        points, tets, *_ = generator.tetrahedralize(quality=True, minratio=1.5, quiet=True, **bounded)
    except Exception as err:  # TetGen reports self-intersections and the like as RuntimeError
        raise ValueError(f"mesh: TetGen could not fill the surface ({type(err).__name__}: {err})") from None
    if len(tets) == 0:
        raise ValueError("mesh: TetGen produced no tetrahedra (is the surface closed and not flat?)")
    return np.asarray(points, dtype=np.float64), np.asarray(tets, dtype=np.int64)


def mesh_tets(path: str, center=(0.0, 0.0, 0.0), scale: float = 1.0, max_volume: float | None = None):
    """Tetrahedralised OBJ surface, scaled by `scale` about its bounding-box centre, which is
    moved to `center` [m]. Cached per (file, modification time, placement). Read-only arrays."""
    resolved = resolve_mesh_path(path)
    return _tetrahedralised(str(resolved), os.stat(resolved).st_mtime_ns, tuple(float(c) for c in center),
                            float(scale), None if max_volume is None else float(max_volume))
