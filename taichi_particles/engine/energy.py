"""Energy bookkeeping of a recorded run, by the engine's own forces.

Per frame, for the living particles:

    kinetic    K = Σ_i ½ m_i |v_i|²                       [J]
    potential  U = Σ_forces U_force                         [J]
               gravity  U = −Σ_i m_i g·x_i   (m g h)
               springs  U = Σ_s ½ k_s (|x_a − x_b| − r)²
    total      E = K + U

Each conservative force reports its own U (`potential`, forces/base.py); the others
(drag, wind, turbulence, vortex, buoyancy, aerodynamic) have none and are listed in
`Energies.notes`, with colliders, spring damping and emitters: with any of them E is
not conserved. The trajectory's scene (static["scene"]) is rebuilt as a Simulation and
each frame's x, v (and alive) are loaded into its State before one reduction kernel.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import taichi as ti

from ..errors import SceneError
from .arena import FieldArena, adopt
from .record import RECORD, field_dtype

NO_SCENE = "this trajectory has no scene; re-run with a newer taichi-particles"


@dataclass
class Energies:
    """Energy per frame of a run: t (F,) [s], kinetic (F,) [J], potentials {force name: (F,) [J]},
    and notes (one line each: why the total may not be conserved)."""

    t: np.ndarray
    kinetic: np.ndarray
    potentials: dict[str, np.ndarray] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def potential(self) -> np.ndarray:
        """U (F,) [J], the sum over the conservative forces"""
        return sum(self.potentials.values(), np.zeros_like(self.kinetic))

    @property
    def total(self) -> np.ndarray:
        """E = K + U (F,) [J]"""
        return self.kinetic + self.potential


def _drop_none(value):
    """A JSON scene without its null keys (the schema's 'not given', as Simulation dumps it)."""
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_drop_none(v) for v in value]
    return value


def scene_of(data, where: str):
    """The validated Scene stored in a trajectory (TrajectoryData); SceneError if it has none."""
    from ..scene.schema import Scene, validated

    if "scene" not in data.static:
        raise SceneError((), NO_SCENE, file=where)
    try:
        return validated(Scene, _drop_none(json.loads(str(data.static["scene"]))))
    except (ValueError, SceneError) as err:
        raise SceneError(("scene",), f"the stored scene is not valid: {err}", file=where) from None


@ti.data_oriented
class EnergyMeter:
    """One reduction kernel over a Simulation's State: totals[0] = K, totals[1 + k] = U of
    the k-th conservative force (unary ones first, then n-ary)."""

    def __init__(self, sim):
        model = sim.model
        self.state = sim.state
        self.unary = [f for f in model.unary if f.conservative]
        self.nary = [f for f in model.nary if f.conservative]
        self.names = [f.type_name for f in self.unary + self.nary]
        arena = FieldArena()
        self.totals = arena.scalar(ti.f64, 1 + len(self.names))
        """[K, U_1, ...] [J] of the last `measure`"""
        arena.finalize()
        adopt(self, arena)  # freed at a later reap (destroying a tree drops every compiled kernel)
        self.notes = notes_for(sim)

    @ti.kernel
    def measure(self):
        s = self.state
        for k in range(ti.static(1 + len(self.names))):
            self.totals[k] = 0.0
        for i in range(s.n):
            if s.is_alive(i):
                m = s.get("mass", i)
                self.totals[0] += ti.cast(0.5 * m * s.v[i].dot(s.v[i]), ti.f64)  # K = ½ m |v|²
                for k, force in ti.static(enumerate(self.unary)):
                    self.totals[1 + k] += ti.cast(force.potential(i, s.x[i], s.v[i], m), ti.f64)
        for k, force in ti.static(enumerate(self.nary)):
            force.potential(s, self.totals, ti.static(1 + len(self.unary) + k))

    def frame(self, frame: dict) -> np.ndarray:
        """[K, U_1, ...] [J] of one recorded frame (x, v, alive arrays)."""
        s = self.state
        for name in ("x", "v", "alive"):
            if s.is_field(name):
                s.fields[name].from_numpy(np.ascontiguousarray(frame[name], dtype=field_dtype(RECORD[name], s.real)))
        self.measure()
        return self.totals.to_numpy()


def notes_for(sim) -> list[str]:
    """Why a run's total energy may change: forces without a potential, damping, collisions, emitters."""
    notes = []
    without = sorted({f.type_name for f in sim.model.unary + sim.model.nary if not f.conservative})
    if without:
        notes.append(f"no potential for {', '.join(without)}: energy is not conserved with them")
    if sim.springs is not None and np.any(sim.springs.arrays()["kd"] > 0):
        notes.append("springs are damped (kd > 0): energy decreases")
    if sim.colliders:
        notes.append("colliders change energy at contacts (restitution, friction)")
    if sim.emitters:
        notes.append("emitters add and remove particles (masses drawn at birth are not recorded)")
    return notes


def trajectory_energies(data, where: str) -> Energies:
    """Energies of every frame of a trajectory (TrajectoryData), from its stored scene."""
    from .simulation import Simulation

    scene = scene_of(data, where)
    sim = Simulation(scene)
    if sim.state.n != data.n:
        raise SceneError(("scene",), f"the stored scene has {sim.state.n} particle slots, the frames "
                                     f"{data.n}", file=where)
    meter = EnergyMeter(sim)
    rows = np.array([meter.frame(frame) for frame in data.frames()]).reshape(len(data), -1)
    potentials = {}
    for k, name in enumerate(meter.names):  # two forces of one type: gravity, gravity_2
        key = name if name not in potentials else f"{name}_{k + 1}"
        potentials[key] = rows[:, 1 + k]
    return Energies(np.asarray(data.t, np.float64), rows[:, 0], potentials, meter.notes)
