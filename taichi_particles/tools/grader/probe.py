"""A tiny float64 Simulation whose forces can be read at chosen states.

`ForceProbe(sim).forces(x, v, mass)` loads x [m], v [m/s] (n, 3) and mass [kg] (n,) into
the simulation's State and returns the total force [N] on every particle, (n, 3), computed
by the system's own solver interface (`accumulate_forces`, then `total_force` per particle,
exactly what an integrator's stage sees). `potential(x)` returns U [J] summed over the
conservative forces (energy.EnergyMeter, the reduction the energy plots use).
"""

import warnings

import numpy as np
import taichi as ti

from ...engine.arena import FieldArena, adopt
from ...engine.energy import EnergyMeter


def _note_shape(shapes: list, value) -> None:
    """At compile time: record the shape of what a force returned (() for a scalar)."""
    try:
        shapes.append(tuple(value.get_shape()))
    except Exception:  # a scalar expression has no shape
        shapes.append(())


@ti.data_oriented
class ForceProbe:
    def __init__(self, sim):
        self.sim, self.state = sim, sim.state
        arena = FieldArena()
        self.out = arena.vector(3, ti.f64, max(sim.state.n, 1))
        """the force [N] on each particle from the last `evaluate`, (n, 3)"""
        arena.finalize()
        adopt(self, arena)
        self.shapes: list[tuple] = []
        """shape of each unary force's return value, noted while compiling"""
        self.meter = None

    @ti.kernel
    def evaluate(self, system: ti.template()):
        system.accumulate_forces()
        s = system.state
        for i in range(s.n):
            x, v = s.x[i], s.v[i]
            for force in ti.static(system.parts.unary):
                _note_shape(self.shapes, force.force(i, x, v, s.get("mass", i)))
            self.out[i] = ti.cast(system.total_force(i, x, v), ti.f64)
            system.clear_force(i)

    def load(self, x, v=None, mass=None) -> None:
        s = self.state
        dtype = s.numpy_float
        s.fields["x"].from_numpy(np.ascontiguousarray(x, dtype=dtype))
        if v is not None:
            s.fields["v"].from_numpy(np.ascontiguousarray(v, dtype=dtype))
        if mass is not None:
            mass = np.asarray(mass, np.float64)
            for name, values in (("mass", mass), ("inv_mass", 1.0 / mass)):
                if not s.is_field(name):
                    raise ValueError(f"{name} is compiled in (every particle has the same mass)")
                s.fields[name].from_numpy(np.ascontiguousarray(values, dtype=dtype))

    def forces(self, x, v, mass=None) -> np.ndarray:
        """Total force [N], (n, 3), at positions x and velocities v (n, 3) (and masses, (n,))."""
        self.load(x, v, mass)
        with warnings.catch_warnings():  # Taichi warns that _note_shape is plain Python: it is meant to be
            warnings.simplefilter("ignore", SyntaxWarning)
            self.evaluate(self.sim.system)
        return self.out.to_numpy()[: self.state.n]

    def potential(self, x) -> float:
        """U [J] at positions x (n, 3), summed over the conservative forces."""
        if self.meter is None:
            self.meter = EnergyMeter(self.sim)
        self.load(x)
        self.meter.measure()
        return float(self.meter.totals.to_numpy()[1:].sum())
