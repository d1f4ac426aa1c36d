"""The Warp side of `bench cloth`: NVIDIA Warp's cloth workload, written here from its definition.

A dim × dim grid hanging in the x–y plane (particle (x, y) at (0.1·x, −0.1·y, 0),
row 0 on top, as `meshes.cloth_grid` lays it out), mass 0.1 kg, the two top
corners fixed (inverse mass 0), springs of k = 1000 N/m and damping 10 N·s/m:
stretch to (x±1, y) and (x, y±1), bend to (x±2, y) and (x, y±2), shear along both
diagonals of every cell. Semi-implicit Euler with g = −9.81 m/s²: per substep one
launch computes the spring forces, each spring once, scattered with atomic adds
(as Warp's own example does), and one integrates and clears the accumulator.

    f_i −= [k (L − r) + k_d (Δv·d)] d,   f_j += the same,   d = (x_i − x_j)/L, L = |x_i − x_j|
    v ← v + h (f w + g),   x ← x + h v           (w = 1/m; 0 for a fixed particle)

This module imports warp, so only `bench/cloth.py` imports it, and only when asked.
"""
import numpy as np
import warp as wp

wp.config.quiet = True


@wp.kernel
def spring_forces(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), pairs: wp.array(dtype=wp.int32, ndim=2),
                  rest: wp.array(dtype=float), ks: wp.array(dtype=float), kd: wp.array(dtype=float),
                  f: wp.array(dtype=wp.vec3)):
    s = wp.tid()
    i = pairs[s, 0]
    j = pairs[s, 1]
    l = x[i] - x[j]
    length = wp.length(l)
    d = l / length
    fs = d * (ks[s] * (length - rest[s]) + kd[s] * wp.dot(d, v[i] - v[j]))
    wp.atomic_sub(f, i, fs)
    wp.atomic_add(f, j, fs)


@wp.kernel
def integrate(x: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), f: wp.array(dtype=wp.vec3),
              inv_mass: wp.array(dtype=float), g: wp.vec3, h: float):
    i = wp.tid()
    w = inv_mass[i]
    if w > 0.0:
        v1 = v[i] + (f[i] * w + g) * h
        x[i] = x[i] + v1 * h
        v[i] = v1
    f[i] = wp.vec3(0.0, 0.0, 0.0)


def grid_springs(dim: int) -> np.ndarray:
    """(S, 2) int32 pairs of the workload's springs, built here independently of meshes.cloth."""
    index = np.arange(dim * dim).reshape(dim, dim)  # index[y, x] = y·dim + x
    blocks = [(index[:, :-1], index[:, 1:]), (index[:-1, :], index[1:, :]),  # stretch
              (index[:, :-2], index[:, 2:]), (index[:-2, :], index[2:, :]),  # bend
              (index[:-1, :-1], index[1:, 1:]), (index[:-1, 1:], index[1:, :-1])]  # shear
    return np.concatenate([np.stack([a.ravel(), b.ravel()], axis=1) for a, b in blocks]).astype(np.int32)


class WarpCloth:
    """The workload on Warp's CPU device; `frame()` advances 1/fps s in `substeps` substeps."""

    def __init__(self, dim: int, spacing: float, mass: float, k: float, damping: float, g: float, fps: float,
                 substeps: int):
        wp.init()
        self.device = "cpu"
        self.dim, self.substeps, self.h = dim, substeps, 1.0 / fps / substeps
        xs, ys = np.meshgrid(np.arange(dim), np.arange(dim))
        self.x0 = np.stack([xs.ravel() * spacing, -ys.ravel() * spacing, np.zeros(dim * dim)], axis=1).astype(np.float32)
        inv_mass = np.full(dim * dim, 1.0 / mass, np.float32)
        inv_mass[[0, dim - 1]] = 0.0  # the two top corners
        pairs = grid_springs(dim)
        rest = np.linalg.norm(self.x0[pairs[:, 0]] - self.x0[pairs[:, 1]], axis=1).astype(np.float32)
        self.springs = len(pairs)
        with wp.ScopedDevice(self.device):
            self.x = wp.array(self.x0, dtype=wp.vec3)
            self.v = wp.zeros(dim * dim, dtype=wp.vec3)
            self.f = wp.zeros(dim * dim, dtype=wp.vec3)
            self.inv_mass = wp.array(inv_mass, dtype=float)
            self.pairs = wp.array(pairs, dtype=wp.int32)
            self.rest = wp.array(rest, dtype=float)
            self.ks = wp.full(len(pairs), k, dtype=float)
            self.kd = wp.full(len(pairs), damping, dtype=float)
        self.g = wp.vec3(0.0, g, 0.0)

    def reset(self) -> None:
        self.x.assign(self.x0)
        self.v.zero_()
        self.f.zero_()

    def frame(self, count: int = 1) -> None:
        """Advance `count` frames: per substep, one launch for the springs and one to integrate."""
        n = self.dim * self.dim
        for _ in range(count * self.substeps):
            wp.launch(spring_forces, dim=self.springs, device=self.device,
                      inputs=[self.x, self.v, self.pairs, self.rest, self.ks, self.kd, self.f])
            wp.launch(integrate, dim=n, device=self.device, inputs=[self.x, self.v, self.f, self.inv_mass, self.g, self.h])
        wp.synchronize_device(self.device)

    def positions(self) -> np.ndarray:
        """(n, 3) [m]"""
        return self.x.numpy()
