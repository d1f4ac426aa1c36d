"""Energy bookkeeping of a run, by the engine's own forces.

Per frame, for the living particles:

    kinetic    K = Σ_i ½ m_i |v_i|²                       [J]
    potential  U = Σ_forces U_force                         [J]
               gravity  U = −Σ_i m_i g·x_i   (m g h)
               springs  U = Σ_s ½ k_s (|x_a − x_b| − r)²
    total      E = K + U

Each conservative force reports its own U (`potential`, forces/base.py); the others
(drag, wind, turbulence, vortex, buoyancy, aerodynamic) have none and are listed in
`Energies.notes`, with colliders, spring damping and emitters: with any of them E is
not conserved. A running Simulation is measured in place (`EnergyMeter(sim)`); a recorded
trajectory from its header alone (`trajectory_energies`): its masses, springs and
[[forces]] tables give the conservative forces again, over a state of the recorded slots
that each frame's x, v and alive are loaded into before one reduction kernel.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import taichi as ti
from pydantic import ValidationError

from .. import runtime
from ..errors import TrajectoryError, from_validation_error
from ..registry import FORCES
from .arena import FieldArena, adopt
from .forces.spatial import SpatialForce
from .forces.springs import Springs
from .neighbours import NeighbourGrid
from .parts import Making
from .record import RECORD, field_dtype
from .state import State

NO_FORCES = "this trajectory does not record its forces and masses; re-run with a newer taichi-particles"


@dataclass
class Energies:
    """Energy per frame of a run: t (F,) [s], kinetic (F,) [J], potentials {force name: (F,) [J]},
    and notes (one line each: why the total may not be conserved)."""

    t: np.ndarray
    kinetic: np.ndarray
    potentials: dict[str, np.ndarray] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    virial: np.ndarray | None = None
    """W = Σ_{i<j} d_ij · f_ij (F,) [J] of the spatial forces (pressure.py), or None without one"""

    @property
    def potential(self) -> np.ndarray:
        """U (F,) [J], the sum over the conservative forces"""
        return sum(self.potentials.values(), np.zeros_like(self.kinetic))

    @property
    def total(self) -> np.ndarray:
        """E = K + U (F,) [J]"""
        return self.kinetic + self.potential


@ti.data_oriented
class EnergyMeter:
    """One reduction kernel over a State: totals[0] = K, totals[1 + k] = U of the k-th
    conservative force (unary ones first, then n-ary). `EnergyMeter(sim)`: a Simulation's."""

    def __init__(self, sim):
        self.setup(sim.state, [*sim.parts.unary, *sim.parts.nary], notes_for(sim.model.header))

    @classmethod
    def over(cls, state, forces: list, notes: list[str]) -> "EnergyMeter":
        """A meter of the conservative ones among `forces` over `state`."""
        meter = cls.__new__(cls)
        meter.setup(state, forces, notes)
        return meter

    def setup(self, state, forces: list, notes: list[str]) -> None:
        self.state = state
        self.unary = [f for f in forces if f.kind == "unary" and f.conservative]
        self.nary = [f for f in forces if f.kind == "nary" and f.conservative]
        self.names = [f.type_name for f in self.unary + self.nary]
        self.spatial = [f for f in self.nary if isinstance(f, SpatialForce)]
        arena = FieldArena()
        self.totals = arena.scalar(ti.f64, 1 + len(self.names))
        """[K, U_1, ...] [J] of the last `measure`"""
        self.virial = arena.scalar(ti.f64, 1)
        """[W] [J]: the spatial forces' pair virial Σ_{i<j} d_ij · f_ij at the last `measure`"""
        arena.finalize()
        adopt(self, arena)  # freed at a later reap (destroying a tree drops every compiled kernel)
        self.notes = notes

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
        self.virial[0] = 0.0
        for force in ti.static(self.spatial):
            force.virial(s, self.virial, 0)

    def frame(self, frame: dict) -> np.ndarray:
        """[K, U_1, ...] [J] of one recorded frame (x, v, alive arrays)."""
        s = self.state
        for name in ("x", "v", "alive"):
            if s.is_field(name):
                s.fields[name].from_numpy(np.ascontiguousarray(frame[name], dtype=field_dtype(RECORD[name], s.real)))
        self.measure()
        return self.totals.to_numpy()


def notes_for(header) -> list[str]:
    """Why a run's total energy may change (from its header, io/header.py): forces without a
    potential, spring damping, collisions, emitters."""
    notes = []
    without = sorted({entry["type"] for entry in header.forces
                      if FORCES.get(entry["type"]) is not None and not FORCES[entry["type"]].conservative})
    if without:
        notes.append(f"no potential for {', '.join(without)}: energy is not conserved with them")
    if header.spring_kd is not None and np.any(header.spring_kd > 0):
        notes.append("springs are damped (kd > 0): energy decreases")
    if header.colliders:
        notes.append("colliders change energy at contacts (restitution, friction)")
    if header.emitters:
        notes.append("emitters add and remove particles (masses drawn at birth are not recorded)")
    return notes


def recorded_forces(header, making: Making, where: str) -> list:
    """The conservative forces of a recording, made again from its header: its [[forces]] tables
    (each through its type's parameter model) and its springs."""
    forces = []
    for k, entry in enumerate(header.forces):
        kind = entry.get("type")
        cls = FORCES.get(kind) if isinstance(kind, str) else None
        if cls is None:
            raise TrajectoryError(("forces", k, "type"), f"unknown force type {kind!r} (this process "
                                                         f"knows: {', '.join(sorted(FORCES))})", file=where)
        try:
            params = cls.Params.model_validate({key: value for key, value in entry.items() if key != "type"})
        except ValidationError as err:
            bad = from_validation_error(err, cls.Params, ("forces", k))
            raise TrajectoryError(bad.path, bad.message, file=where) from None
        if cls.conservative:
            forces.append(cls.make(cls.spec_for(params, header, ("forces", k)), making))  # (the header says species_names)
    cutoffs = [cls.cutoff(params) for cls, params in ((type(f), f.params) for f in forces) if cls.kind == "nary"]
    cutoffs = [c for c in cutoffs if c is not None]
    if cutoffs:  # spatial forces: every pair, in the recorded box (a few frames, not a run)
        box = header.box
        grid = NeighbourGrid(making.arena, making.real, header.n, max(cutoffs), 0.0, 1, all_pairs=True,
                             box=None if box is None else (box.lo, box.hi, box.periodic))
        forces.append(grid)
        for force in forces:
            force.link(forces)
        forces.remove(grid)
    if len(header.springs):
        forces.append(Springs(header.springs, header.spring_ks, header.spring_kd, header.spring_rest, header.n,
                              making.real, making.arena))
    return forces


def trajectory_energies(data, where: str) -> Energies:
    """Energies of every frame of a trajectory (TrajectoryData), from its header and frames."""
    header = data.header(where)
    runtime.init("cpu")  # (a command-line plot starts no Simulation that would)
    if "forces" not in data.static or header.mass is None or (len(header.springs) and header.spring_ks is None):
        raise TrajectoryError((), NO_FORCES, file=where)
    real = ti.f64 if data.frame(0)["x"].dtype == np.float64 else ti.f32
    arena = FieldArena()
    mass = np.asarray(header.mass, np.float64)
    initial = {"mass": mass, "inv_mass": np.where(mass > 0, 1.0 / np.where(mass > 0, mass, 1.0), 0.0)}
    if header.charge is not None:
        initial["charge"] = np.asarray(header.charge, np.float64)
    if header.species is not None:
        initial["species"] = np.asarray(header.species, np.float64)
    with arena.building():  # a bad table leaves no half-built field tree behind
        state = State(header.n, real, arena, initial, {"x", "v", "alive"})
        forces = recorded_forces(header, Making(real, arena, header.n, tunable=False), where)
        arena.finalize()
    adopt(state, arena)
    state.load()  # the masses (a field when they differ)
    for force in forces:
        force.bind(state, None)
        force.upload()
    meter = EnergyMeter.over(state, forces, notes_for(header))
    rows, virials = [], []
    for frame in data.frames():
        rows.append(meter.frame(frame))
        virials.append(meter.virial.to_numpy()[0])
    rows = np.array(rows).reshape(len(data), -1)
    potentials = {}
    for k, name in enumerate(meter.names):  # two forces of one type: gravity, gravity_2
        key = name if name not in potentials else f"{name}_{k + 1}"
        potentials[key] = rows[:, 1 + k]
    return Energies(np.asarray(data.t, np.float64), rows[:, 0], potentials, meter.notes,
                    np.array(virials) if meter.spatial else None)
