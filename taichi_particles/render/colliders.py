"""The colliders as drawn: their surfaces and what the auto camera frames of them, from the
shapes a recording's header stores (io/header.py ColliderShape: each collider class says,
at build time, what to draw, e.g. a sphere's icosphere, nothing for a horizontal floor,
which the renderers draw as the checkered ground, and what to frame, its bounding box, or
nothing for unbounded planes).

Framing rule: a collider whose bounding box is at most FRAME_WHOLE times the
particles' size is framed whole (the sphere a cloth falls on); of a bigger one
(a planet, a wall, a container) only the part of its box nearest the particles:
their bounding box clamped into it (like the floor under them), so it cannot
blow up the picture. The simulation box (a `WholeBox` in a Look's framing) is
always framed whole: its wireframe is the edge of the domain the particles wrap in.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


FRAME_WHOLE = 4.0
"""colliders up to this many times the particles' size are framed whole"""
MIN_SIZE = 1.0
"""[m] the particles' size used for framing and drawing is at least this (one particle: 1 m)"""


@dataclass(frozen=True)
class WholeBox:
    """An extent (lo (3,), hi (3,)) [m] the automatic camera frames whole, whatever its size:
    the simulation box drawn as a wireframe (draw.draw_box)."""

    lo: np.ndarray
    hi: np.ndarray
    whole = True

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.lo, np.float64), np.asarray(self.hi, np.float64)


def particle_size(points: np.ndarray) -> float:
    """The largest edge [m] of the points' bounding box, at least MIN_SIZE."""
    points = points[np.isfinite(points).all(axis=1)] if len(points) else points
    return max(float((points.max(axis=0) - points.min(axis=0)).max()), MIN_SIZE) if len(points) else MIN_SIZE


def surfaces(shapes: list, points: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices (V, 3) [m], triangles (T, 3)) to draw for each collider shape (io/header.py) that
    has a surface; unbounded ones (tilted planes) are drawn around their point, sized by the
    particles `points` (P, 3)."""
    reach = particle_size(points)
    drawn = [shape.surface(reach) for shape in shapes]
    return [s for s in drawn if s is not None]


def framed(points: np.ndarray, shapes: list) -> np.ndarray:
    """The particles' points (P, 3) [m] and the corners of the collider extents (shapes,
    io/header.py) the auto camera should see too (see the module's framing rule; a shape whose
    `whole` is true, the simulation box, is framed whole)."""
    boxes = [(box, getattr(shape, "whole", False)) for shape in shapes if (box := shape.box()) is not None]
    if not boxes:
        return points
    finite = points[np.isfinite(points).all(axis=1)] if len(points) else np.zeros((0, 3))
    size = particle_size(finite)
    signs = np.array([[sx, sy, sz] for sx in (0, 1) for sy in (0, 1) for sz in (0, 1)])
    extra = []
    for (lo, hi), whole in boxes:
        if not whole and len(finite) and float((hi - lo).max()) > FRAME_WHOLE * size:
            # the particles' box clamped into the collider's: the part of it nearest them
            lo, hi = np.clip(finite.min(axis=0), lo, hi), np.clip(finite.max(axis=0), lo, hi)
        extra.append(lo + signs * (hi - lo))
    return np.concatenate([finite, *extra]) if extra else finite
