"""Model: what does not change during a run (masses, forces, colliders, dt)."""

import numpy as np
import taichi as ti


@ti.data_oriented
class Model:
    """Static parameters. Masses are stored per particle only when they differ
    (or some particle is pinned); otherwise one scalar, so a uniform scene reads
    no per-particle mass. Pinned particles have inverse mass 0."""

    def __init__(self, masses: np.ndarray, pinned: np.ndarray, real, forces, springs, colliders, dt: float,
                 has_lifespan: bool, position_limit: float):
        n = len(masses)
        self.n, self.real = n, real
        self.uniform_mass = bool(n == 0 or (np.all(masses == masses[0]) and not pinned.any()))
        inv = np.where(pinned, 0.0, 1.0 / np.where(masses > 0, masses, 1.0))
        shape = () if self.uniform_mass else n
        self.mass_field = ti.field(real, shape)
        self.inv_mass_field = ti.field(real, shape)
        if self.uniform_mass:
            self.mass_field[None] = float(masses[0]) if n else 1.0
            self.inv_mass_field[None] = float(inv[0]) if n else 1.0
        else:
            dtype = np.float64 if real == ti.f64 else np.float32
            self.mass_field.from_numpy(masses.astype(dtype))
            self.inv_mass_field.from_numpy(inv.astype(dtype))
        self.masses, self.pinned = masses, pinned
        self.forces = forces
        """unary force objects, inlined in the per-particle loop"""
        self.springs = springs
        """Springs or None"""
        self.colliders = colliders
        self.has_lifespan = has_lifespan
        self.dt = ti.field(real, ())
        """time step [s] (a field: changing it does not recompile)"""
        self.dt[None] = dt
        self.position_limit = ti.field(real, ())
        self.position_limit[None] = position_limit

    @ti.func
    def mass(self, i):
        m = ti.cast(0, self.real)
        if ti.static(self.uniform_mass):
            m = self.mass_field[None]
        else:
            m = self.mass_field[i]
        return m

    @ti.func
    def inv_mass(self, i):
        w = ti.cast(0, self.real)
        if ti.static(self.uniform_mass):
            w = self.inv_mass_field[None]
        else:
            w = self.inv_mass_field[i]
        return w
