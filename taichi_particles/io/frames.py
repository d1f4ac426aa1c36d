"""The living particles of a recorded frame, as every exporter writes them (export.py, export_usd.py)."""
from __future__ import annotations

import numpy as np

NAMES = {"v": "velocity"}
"""point-data names of per-frame arrays that are not called what the record calls them"""


def frame_name(k: int, count: int, suffix: str) -> str:
    """frame_00000.vtu: the frame number zero-padded to 5 digits (more if the run has more frames)."""
    width = max(5, len(str(max(count - 1, 0))))
    return f"frame_{k:0{width}d}.{suffix}"


def living(frame: dict, static: dict) -> dict:
    """The living particles of one frame.

    Returns {"ids": (m,) particle indices, "points": (m, 3) [m], "data": name → (m, ...)}:
    velocity, color, radius, age and the other per-frame arrays, colour and radius from
    `static` when they are stored once.
    """
    alive = np.asarray(frame["alive"], bool)
    ids = np.flatnonzero(alive)
    data = {}
    for key in ("v", "color", "radius"):  # first, in this order, where the trajectory has them
        source = frame if key in frame else static
        if key in source:
            data[NAMES.get(key, key)] = np.asarray(source[key])[ids]
    for key, value in frame.items():
        if key not in ("x", "v", "alive", "color", "radius"):
            data[NAMES.get(key, key)] = np.asarray(value)[ids]
    return {"ids": ids, "points": np.asarray(frame["x"])[ids], "data": data}


def reindex(cells, alive: np.ndarray) -> np.ndarray:
    """Cells (C, k) of global particle indices whose every corner lives, as indices into the
    living points: remap[cells], remap = cumsum(alive) − 1. Returns (C', k) int32."""
    cells = np.asarray(cells)
    if not cells.size:
        return np.zeros((0, cells.shape[1]), np.int32)
    remap = np.cumsum(alive) - 1
    keep = alive[cells].all(axis=1)
    return remap[cells[keep]].astype(np.int32)
