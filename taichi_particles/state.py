"""Per-particle state as structure-of-arrays Taichi fields (created after ti.init)."""
from __future__ import annotations

import numpy as np
import taichi as ti


@ti.data_oriented
class State:
    """Everything that changes during a run. n particles, float type `real`."""

    def __init__(self, n: int, real, arena):
        self.n, self.real = n, real
        self.x = arena.vector(3, real, n)
        """positions [m], (n, 3)"""
        self.v = arena.vector(3, real, n)
        """velocities [m/s], (n, 3)"""
        self.f = arena.vector(3, real, n)
        """force accumulator for n-ary forces [N], (n, 3)"""
        self.age = arena.scalar(real, n)
        """age [s], (n,)"""
        self.lifespan = arena.scalar(real, n)
        """lifespan [s], (n,); infinite when the particle never dies"""
        self.alive = arena.scalar(ti.i8, n)
        """1 while alive, (n,)"""
        self.color = arena.vector(3, ti.f32, n)
        """RGB in [0, 1], (n, 3)"""
        self.radius = arena.scalar(ti.f32, n)
        """[m], (n,)"""

    @property
    def numpy_float(self):
        return np.float64 if self.real == ti.f64 else np.float32

    def load(self, x, v, lifespan, color, radius) -> None:
        """Fill from numpy arrays: x, v (n, 3); lifespan, radius (n,); color (n, 3)."""
        f = self.numpy_float
        self.x.from_numpy(np.asarray(x, f))
        self.v.from_numpy(np.asarray(v, f))
        self.f.fill(0)
        self.age.fill(0)
        self.lifespan.from_numpy(np.asarray(lifespan, f))
        self.alive.fill(1)
        self.color.from_numpy(np.asarray(color, np.float32))
        self.radius.from_numpy(np.asarray(radius, np.float32))
