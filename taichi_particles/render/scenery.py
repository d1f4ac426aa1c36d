"""The colliders as drawn: their record in a trajectory, their surfaces and what the
auto camera frames of them.

A trajectory stores the scene's colliders once as `colliders`, a JSON list of
tables, each `{"type": ..., <its parameters>}` exactly as in `[[colliders]]`,
so `render TRAJ` redraws them. Each collider class says what to draw
(`surface`, e.g. a sphere's icosphere; None for a horizontal floor, which the
renderers draw as the checkered ground) and what to frame (`extent`, its
bounding box; None for unbounded planes).

Framing rule: a collider whose bounding box is at most FRAME_WHOLE times the
particles' size is framed whole (the sphere a cloth falls on); of a bigger one
(a planet, a wall, a container) only the part of its box nearest the particles:
their bounding box clamped into it (like the floor under them), so it cannot
blow up the picture.
"""
from __future__ import annotations

import json

import numpy as np

from ..errors import SceneError

FRAME_WHOLE = 4.0
"""colliders up to this many times the particles' size are framed whole"""
MIN_SIZE = 1.0
"""[m] the particles' size used for framing and drawing is at least this (one particle: 1 m)"""


def colliders_json(scene) -> str:
    """The scene's colliders as a JSON list of `{"type": ..., parameters}` tables."""
    return json.dumps([{"type": cls.type_name, **params.model_dump(mode="json")}
                       for cls, params in scene.typed_params("colliders")])


def colliders_from_json(text, where: str = "") -> list:
    """(class, validated Params) per collider of a trajectory's `colliders` entry; a bad
    entry is a SceneError with the key path (colliders, k, ...) and the file, checked as
    a scene's [[colliders]] entries are (schema.entry_params)."""
    from ..engine.collisions import COLLIDERS
    from ..scene.schema import TypedSpec, entry_params

    try:
        entries = json.loads(str(text))
    except ValueError:
        raise SceneError(("colliders",), "is not JSON", file=where) from None
    if not isinstance(entries, list):
        raise SceneError(("colliders",), "is not a JSON list of collider tables", file=where)
    rows = []
    for k, entry in enumerate(entries):
        if not isinstance(entry, dict) or not isinstance(entry.get("type"), str):
            raise SceneError(("colliders", k, "type"), "missing: each collider table needs a type", file=where)
        try:
            rows.append((COLLIDERS.get(entry["type"]), entry_params(COLLIDERS, TypedSpec(**entry), ("colliders", k))))
        except SceneError as err:
            err.file = where
            raise
    return rows


def particle_size(points: np.ndarray) -> float:
    """The largest edge [m] of the points' bounding box, at least MIN_SIZE."""
    points = points[np.isfinite(points).all(axis=1)] if len(points) else points
    return max(float((points.max(axis=0) - points.min(axis=0)).max()), MIN_SIZE) if len(points) else MIN_SIZE


def surfaces(colliders: list, points: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices (V, 3) [m], triangles (T, 3)) to draw for each collider that has a surface;
    unbounded ones (tilted planes) are drawn around their point, sized by the particles `points` (P, 3)."""
    reach = particle_size(points)
    drawn = [cls.surface(params, reach) for cls, params in colliders]
    return [s for s in drawn if s is not None]


def framed(points: np.ndarray, colliders: list) -> np.ndarray:
    """The particles' points (P, 3) [m] and the corners of the collider extents the auto
    camera should see too (see the module's framing rule)."""
    boxes = [box for box in (cls.extent(params) for cls, params in colliders) if box is not None]
    if not boxes:
        return points
    finite = points[np.isfinite(points).all(axis=1)] if len(points) else np.zeros((0, 3))
    size = particle_size(finite)
    signs = np.array([[sx, sy, sz] for sx in (0, 1) for sy in (0, 1) for sz in (0, 1)])
    extra = []
    for lo, hi in boxes:
        if len(finite) and float((hi - lo).max()) > FRAME_WHOLE * size:
            # the particles' box clamped into the collider's: the part of it nearest them
            lo, hi = np.clip(finite.min(axis=0), lo, hi), np.clip(finite.max(axis=0), lo, hi)
        extra.append(lo + signs * (hi - lo))
    return np.concatenate([finite, *extra]) if extra else finite
