"""Model: what does not change during a run (masses, forces, colliders, dt)."""

import numpy as np
import taichi as ti


@ti.data_oriented
class Model:
    """Static parameters. Masses are stored per particle only when they differ
    (or some particle is pinned); otherwise one scalar, so a uniform scene reads
    no per-particle mass. Pinned particles have inverse mass 0."""

    def __init__(self, masses: np.ndarray, pinned: np.ndarray, real, forces, springs, colliders, dt: float,
                 has_lifespan: bool, position_limit: float, arena):
        n = len(masses)
        self.n, self.real = n, real
        self.uniform_mass = bool(n == 0 or (np.all(masses == masses[0]) and not pinned.any()))
        inv = np.where(pinned, 0.0, 1.0 / np.where(masses > 0, masses, 1.0))
        # A uniform mass is compiled in as a constant (mass is not a tunable).
        self.uniform_mass_value = float(masses[0]) if n else 1.0
        self.uniform_inv_mass_value = float(inv[0]) if n else 1.0
        self.inverse_masses = inv
        if not self.uniform_mass:
            self.mass_field = arena.scalar(real, n)
            self.inv_mass_field = arena.scalar(real, n)
        self.masses, self.pinned = masses, pinned
        self.forces = forces
        """unary force objects, inlined in the per-particle loop"""
        self.springs = springs
        """Springs or None"""
        self.colliders = colliders
        self.has_lifespan = has_lifespan
        self.dt = dt
        """time step [s]; passed to the step kernels as an argument, so changing it does not recompile"""
        self.substeps = 1
        """integrator steps of length dt/substeps per step (runtime setting, no recompile)"""
        self.position_limit = position_limit
        """watchdog bound on |x| [m], compiled in"""

    def upload(self) -> None:
        """Write the per-particle masses (after the arena is finalised)."""
        if not self.uniform_mass:
            dtype = np.float64 if self.real == ti.f64 else np.float32
            self.mass_field.from_numpy(self.masses.astype(dtype))
            self.inv_mass_field.from_numpy(self.inverse_masses.astype(dtype))

    @ti.func
    def mass(self, i):
        if ti.static(self.uniform_mass):
            return ti.cast(self.uniform_mass_value, self.real)
        else:
            return self.mass_field[i]

    @ti.func
    def inv_mass(self, i):
        if ti.static(self.uniform_mass):
            return ti.cast(self.uniform_inv_mass_value, self.real)
        else:
            return self.inv_mass_field[i]
