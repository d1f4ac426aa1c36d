"""A rope (or chain): segments + 1 particles from `start` to `end`, joined by springs.

- stretch springs join neighbours (i, i+1), rest length ℓ = length / segments;
- bend springs join second neighbours (i, i+2), rest length 2ℓ (a straight rope
  is the unbent shape).

A taut rope (length ≤ |end − start|) starts on the straight line, evenly spaced. A
slack one (length > |end − start|) starts, at rest length, on the circular arc
through start and end that bulges downwards (−y; sideways for a vertical chord):
N equal chords of length ℓ on an arc of radius R and half-angle α satisfy
2R sin(α/N) = ℓ and 2R sin α = C = |end − start|, so α solves
sin α / (N sin(α/N)) = C / length, a decreasing function of α on (0, π).
"""
from __future__ import annotations

import numpy as np

PIN_NAMES = ("start", "end", "both", "none")
DOWN = np.array([0.0, -1.0, 0.0])


def rope_positions(start, end, segments: int, length: float | None = None) -> np.ndarray:
    """(segments + 1, 3) positions [m] ordered start → end (see the module docstring)."""
    start, end = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
    if not np.linalg.norm(end - start) > 0:
        raise ValueError("end: must differ from start")
    n = int(segments)
    arc = _arc(start, end, n, length)
    if arc is None:
        return start + np.linspace(0.0, 1.0, n + 1)[:, None] * (end - start)
    centre, radius, alpha, u, sag = arc
    theta = np.linspace(-alpha, alpha, n + 1)[:, None]
    return centre + radius * (np.sin(theta) * u + np.cos(theta) * sag)


def rope_extremes(start, end, segments: int, length: float | None = None) -> np.ndarray:
    """(k, 3) points [m] whose bounding box holds every particle: the ends and, for a
    slack rope, the arc's apex (or, for an arc beyond a half circle, its widest points)."""
    start, end = np.asarray(start, dtype=np.float64), np.asarray(end, dtype=np.float64)
    arc = _arc(start, end, int(segments), length)
    if arc is None:
        return np.stack([start, end])
    centre, radius, alpha, u, sag = arc
    theta = np.array([-min(alpha, np.pi / 2), 0.0, min(alpha, np.pi / 2)])[:, None]
    return np.concatenate([[start, end], centre + radius * (np.sin(theta) * u + np.cos(theta) * sag)])


def _arc(start: np.ndarray, end: np.ndarray, n: int, length: float | None):
    """(centre, radius, α, u, sag) of a slack rope's arc, or None for a straight rope."""
    chord = float(np.linalg.norm(end - start))
    if length is None or length <= chord * (1 + 1e-12) or n == 1:
        return None
    u = (end - start) / chord
    sag = DOWN - DOWN.dot(u) * u
    if np.linalg.norm(sag) < 1e-9:  # a vertical chord: bulge along x
        sag = np.cross(u, [0.0, 0.0, 1.0])
    sag /= np.linalg.norm(sag)
    alpha = arc_half_angle(n, chord / length)
    radius = chord / (2 * np.sin(alpha))
    centre = (start + end) / 2 - sag * radius * np.cos(alpha)
    return centre, radius, alpha, u, sag


def arc_half_angle(segments: int, ratio: float) -> float:
    """α in (0, π) with sin α / (N sin(α/N)) = ratio ∈ (0, 1), by bisection."""
    lo, hi = 0.0, np.pi
    for _ in range(200):
        mid = (lo + hi) / 2
        if np.sin(mid) / (segments * np.sin(mid / segments)) > ratio:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def rope_arrays(start, end, segments: int, length: float | None = None, mass: float = 1.0,
                stretch=None, bend=None, pinned: str = "start") -> dict:
    """A `[[rope]]` entry's particles and springs as numpy arrays.

    start, end [m]; segments ≥ 1; length [m] (default |end − start|); mass [kg] per particle;
    stretch, bend: (ks [N/m], kd [N·s/m]) or None to leave the family out; pinned one of PIN_NAMES.
    Returns positions (n, 3), mass (n,), pinned (n,) bool, pairs (S, 2), ks, kd, rest (S,) and
    kind (S,) (0 stretch, 1 bend); n = segments + 1.
    """
    n = int(segments) + 1
    positions = rope_positions(start, end, segments, length)
    chord = float(np.linalg.norm(np.subtract(end, start)))
    segment = (chord if length is None else float(length)) / int(segments)
    index = np.arange(n)
    families = [(stretch, np.stack([index[:-1], index[1:]], axis=1), segment),
                (bend, np.stack([index[:-2], index[2:]], axis=1), 2 * segment)]
    pairs, ks, kd, rest, kind = [np.zeros((0, 2), np.int64)], [np.zeros(0)], [np.zeros(0)], [np.zeros(0)], [np.zeros(0, np.int64)]
    for k, (spring, p, r) in enumerate(families):
        if spring is None:
            continue
        pairs.append(p.astype(np.int64))
        ks.append(np.full(len(p), float(spring[0])))
        kd.append(np.full(len(p), float(spring[1])))
        rest.append(np.full(len(p), r))
        kind.append(np.full(len(p), k))
    if pinned not in PIN_NAMES:
        raise ValueError(f"pinned: {pinned!r} is not one of {', '.join(PIN_NAMES)}")
    pinned_mask = np.zeros(n, dtype=bool)
    pinned_mask[0] = pinned in ("start", "both")
    pinned_mask[-1] |= pinned in ("end", "both")
    return {"positions": positions, "mass": np.full(n, float(mass)), "pinned": pinned_mask,
            "pairs": np.concatenate(pairs), "ks": np.concatenate(ks), "kd": np.concatenate(kd),
            "rest": np.concatenate(rest), "kind": np.concatenate(kind)}
