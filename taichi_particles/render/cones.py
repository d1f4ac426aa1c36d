"""Agents of a flock drawn as small cones pointing along their velocity (a bird's or fish's heading)."""
import numpy as np

SIDES = 6
"""facets around a cone"""
LENGTH, WIDTH = 4.0, 1.2
"""a cone's length and its base's radius, in particle radii"""


def cone_mesh(x: np.ndarray, v: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cones for agents at x [m] (n, 3) with velocities v [m/s] (n, 3) and radii [m] (n,): apex
    LENGTH/2 radii ahead of x along v, base LENGTH/2 behind (a still agent points along +x).
    Returns (vertices (n·(SIDES + 2), 3), triangles (n·2·SIDES, 3)), wound outwards."""
    x, v = np.asarray(x, np.float64), np.asarray(v, np.float64)
    n = len(x)
    r = np.broadcast_to(np.asarray(radius, np.float64), (n,))[:, None]
    speed = np.linalg.norm(v, axis=1, keepdims=True)
    ahead = np.where(speed > 0, v / np.where(speed > 0, speed, 1.0), np.array([1.0, 0.0, 0.0]))
    helper = np.where(np.abs(ahead[:, :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    side = np.cross(ahead, helper)
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    up = np.cross(ahead, side)
    angles = 2 * np.pi * np.arange(SIDES) / SIDES
    base = x - ahead * (LENGTH / 2) * r
    ring = (base[:, None, :] + WIDTH * r[:, :, None] * (np.cos(angles)[None, :, None] * side[:, None, :]
                                                         + np.sin(angles)[None, :, None] * up[:, None, :]))
    apex = x + ahead * (LENGTH / 2) * r
    vertices = np.concatenate([apex[:, None, :], ring, base[:, None, :]], axis=1).reshape(-1, 3)
    k = np.arange(SIDES)
    one = np.concatenate([np.stack([np.zeros(SIDES, int), 1 + k, 1 + (k + 1) % SIDES], axis=1),  # sides
                          np.stack([np.full(SIDES, SIDES + 1), 1 + (k + 1) % SIDES, 1 + k], axis=1)])  # base
    triangles = (one[None, :, :] + (SIDES + 2) * np.arange(n)[:, None, None]).reshape(-1, 3)
    return vertices, triangles
