"""Simulation: a Model (build.py) made runnable: its fields, parts, State, integrator and
ParticleSystem; `Simulation(scene)` builds the Model first."""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ValidationError

from .. import runtime
from ..errors import ParameterError, SceneError, SceneWarning, SimulationBlowUp, from_validation_error
from ..io.trajectory import Trajectory
from ..registry import INTEGRATORS
from ..scene.schema import Scene, validated
from .arena import FieldArena, adopt, reap
from .build import build, not_a_scene
from .clock import Clock
from .emitters.emitter import PoolOverflow
from .frozen import Frozen
from .memory import available_memory, check_fits
from .model import Model
from .parts import Making, Parts
from .passes.periodic import PeriodicWrap
from .plan import RunPlan, execute
from .record import numpy_dtype
from .stability import stable_dt_for, substeps_for
from .state import State
from .system import WATCH_EVERY, ParticleSystem

HINT = "try a smaller dt, more substeps, or a more stable integrator (symplectic_euler, verlet, rk4)"


@dataclass
class RunStats:
    """Steps taken, and seconds spent compiling (the first step) and stepping."""

    steps: int = 0
    compile_s: float = 0.0
    step_s: float = 0.0


class Simulation:
    """A Model made runnable. `Simulation(scene).run()` returns a Trajectory.

    `model`: a Model (build.py), or a Scene, built first. `tunable=False` compiles every
    parameter and the step in as constants (for runs nothing will tune: `set_param` and
    `set_dt` then refuse). `passes` are extra parts (parts.Part) with a `pre_step(system,
    step, h)` and/or `post_step(system, step, h)` @ti.func and the record attributes they
    `writes` (the shape emitters plug in with).
    """

    worlds = 1
    """copies of the scene simulated side by side (BatchedSimulation, batch.py: more than 1)"""

    def __init__(self, model: Model | Scene, tunable: bool = True, passes=()):
        if not isinstance(model, (Model, Scene)):
            raise not_a_scene("Simulation", model, "a Scene or a Model")
        scene = model.scene if isinstance(model, Model) else model
        real = runtime.real_type(scene.simulation.precision)
        if isinstance(model, Model):  # built earlier (build checked then): do its fields fit now?
            check_fits(scene, real)
        self.model = model = model if isinstance(model, Model) else build(scene)  # build checks before it builds
        """what the simulation was made from (build.py), shared with every other made from it"""
        self.scene = model.scene.copied(update={"simulation": model.scene.simulation.model_copy()})
        """the model's scene, with a [simulation] table of its own (set_dt changes its dt)"""
        sim = self.scene.simulation
        arch = runtime.init(sim.arch)
        self.arrays = dict(model.initial)
        """this simulation's initial values (the Model's arrays; replace one to change what `reset` loads)"""
        reap()  # free the fields of simulations that are gone (a safe moment: nothing is compiling)
        self.arena = arena = FieldArena(self.worlds, model.n // self.worlds)  # (worlds: batch.py)
        with arena.building():  # a SceneError while building leaves no half-built field tree behind
            making = Making(real, arena, model.n, tunable)
            made = [spec.cls.make(spec, making) for spec in model.parts] + list(passes)
            for part in made:
                part.link(made)
            self.parts = parts = Parts.sort(made)
            """the parts by the role each plays in a step (parts.py)"""
            self.forces = [part for part, spec in zip(made, model.parts) if spec.where[:1] == ("forces",)]
            """the [[forces]] entries' parts, in file order (set_param's forces.K)"""
            self.colliders = parts.colliders
            self.emitters = parts.pools
            self.springs = next((f for f in parts.nary if f.type_name == "springs"), None)
            """the scene's Springs (an n-ary force), or None"""
            self.state = State(model.n, real, arena, self.arrays, parts.writes())
            self.clock = Clock(arena) if any(part.uses_clock for part in parts.every) else None
            """the device clock (clock.py), made when some part reads the time"""
            for part in parts.every:
                part.bind(self.state, self.clock)
            self.integrator = INTEGRATORS[sim.integrator](self.state, arena)
            self.integrator.configure(sim)
            self.system = ParticleSystem(parts, self.state, self.integrator, arena, arch, self.clock, dt=sim.dt,
                                         position_limit=sim.position_limit)
            arena.finalize()  # every field exists: allocate them as one SNode tree
        adopt(self, arena)
        for part in parts.every:
            part.upload()  # parameters and data into the fields just allocated
        self.system.substeps = self.resolve_substeps(sim.substeps)
        self.tunable = tunable
        if not tunable:
            for part in parts.every:
                part.freeze()  # parameters compiled in (springs: those the same for every spring)
            self.system.frozen_h = Frozen(sim.dt / self.system.substeps, real)
        self.closed = False
        self.stats = RunStats()
        self.reset()

    def close(self) -> None:
        """Free this simulation's fields (its SNode tree); it is unusable afterwards."""
        self.arena.destroy()
        self.closed = True

    def _usable(self) -> None:
        if self.closed:
            raise RuntimeError("this Simulation is closed; build a new one")

    # -- parameters ---------------------------------------------------------------
    @property
    def dt(self) -> float:
        return self.scene.simulation.dt

    @property
    def time(self) -> float:
        """Simulated time [s] now (time_at the step count)."""
        return self.time_at(self.step_count)

    def time_at(self, step: int) -> float:
        """Simulated time [s] at step count `step` (of the current dt): the time reached when dt
        last changed (float64) plus the integer steps since then times dt, so a set_dt neither
        rescales the time so far nor accumulates rounding step by step."""
        return self._time_base + (step - self._base_step) * self.dt

    def set_dt(self, dt: float) -> None:
        """Change the time step [s] (a kernel argument: no recompile)."""
        self._usable()
        if not self.tunable:
            raise ParameterError(("simulation", "dt"), "this Simulation was built with tunable=False")
        if not (isinstance(dt, (int, float)) and not isinstance(dt, bool) and dt > 0 and math.isfinite(dt)):
            raise ParameterError(("simulation", "dt"), f"must be a finite number > 0, got {dt!r}")
        spec = self.scene.simulation
        try:  # the scene's own checks (e.g. representable in its precision), before anything changes
            validated(type(spec), {**spec.model_dump(exclude_none=True), "dt": float(dt)})
        except SceneError as err:
            raise ParameterError(("simulation", "dt"), err.message) from None
        eps = float(np.finfo(numpy_dtype(self.state.real)).eps)
        duration = spec.step_count() * self.dt
        if dt < eps * max(duration, self.dt):
            warnings.warn(f"dt = {dt:g} s is below the {spec.precision} resolution of this scene's time scale "
                          f"({duration:g} s × ε = {eps * duration:.3g} s): particles may not move", stacklevel=2)
        if self.clock is not None:
            self.clock.rebase(self.system.dt / self.system.substeps)
        self._time_base, self._base_step = self.time, self.step_count  # the time so far, at the old dt
        spec.dt = float(dt)
        self.system.dt = float(dt)

    def reset(self) -> None:
        """Back to the initial state (same compiled kernels)."""
        self._usable()
        self.state.load()
        if self.clock is not None:
            self.clock.reset()
        for part in self.parts.every:
            part.reset()  # device state of passes (emitters' counters)
        self.system.reset_watchdog()
        self.integrator.restart()
        self.step_count = 0
        self._time_base, self._base_step = 0.0, 0  # time_at: the time and step count of the last dt change
        self._pools_full = set()

    def resolve_substeps(self, substeps) -> int:
        """An integer substep count; "auto" asks the stable-step estimate."""
        if substeps != "auto":
            return int(substeps)
        return substeps_for(self.dt, stable_dt_for(self))

    def owner(self, path: str):
        """The force or collider object a parameter path ("forces.1.kd") names."""
        key, index, *_ = path.split(".") + [""]
        parts = {"forces": self.forces, "colliders": self.colliders, "emitters": self.emitters}.get(key)
        if parts is None or not index.lstrip("-").isdigit() or not -len(parts) <= int(index) < len(parts):
            raise ParameterError(tuple(path.split(".")), "no such force, collider or emitter (paths look like "
                                                         "forces.0.g, colliders.0.restitution or emitters.0.rate)")
        return parts[int(index)]

    def set_param(self, path: str, value, world: int | None = None) -> None:
        """Change a tunable parameter without recompiling: ("forces.1.kd", 0.3),
        ("forces.0.g", [0, -1.6, 0]) or one component, ("forces.0.g.1", -1.6).
        `world`: only that world's value (BatchedSimulation); None: every world.
        Every problem raises ParameterError (a SceneError and ValueError) naming the path."""
        self._usable()
        if not isinstance(path, str):
            raise ParameterError((repr(path),), "a parameter path is a string, e.g. \"forces.0.kd\"")
        keys = tuple(path.split("."))
        if not self.tunable:
            raise ParameterError(keys, "this Simulation was built with tunable=False")
        owner = self.owner(path)
        if len(keys) not in (3, 4) or keys[2] not in type(owner.params).model_fields:
            names = ", ".join(type(owner.params).model_fields) or "none"
            raise ParameterError(keys, f"{owner.type_name} has no parameter {'.'.join(keys[2:])!r} (parameters: {names})")
        name = keys[2]
        params = owner.params if world is None else self.world_params(owner, world, keys)
        if len(keys) == 4:
            current = getattr(params, name)
            if isinstance(current, BaseModel) and keys[3] in type(current).model_fields:  # emitters.0.shape.radius
                value = {**current.model_dump(), keys[3]: value}
            else:
                vector = list(current) if isinstance(current, tuple) else None
                if vector is None or not keys[3].isdigit() or int(keys[3]) >= len(vector):
                    raise ParameterError(keys, f"{name} has no component {keys[3]!r}")
                vector[int(keys[3])] = value
                value = vector
        self.integrator.restart()  # the forces change: nothing carried from the last step holds
        try:
            owner.set(name, value) if world is None else owner.set(name, value, world=world)
        except ValidationError as err:
            raise ParameterError(keys, from_validation_error(err, type(owner.params)).message) from None
        except ParameterError as err:  # an emitter's refusal names the key within the emitter
            raise ParameterError(keys, err.message) from None

    def world_params(self, owner, world, keys: tuple):
        """The parameters `owner` has in `world` (a BatchedSimulation's; a Simulation has one world)."""
        raise ParameterError(keys, "world= is for a BatchedSimulation (a Simulation has one world)")

    def tunables(self) -> list[tuple[str, float]]:
        """(path, value) for every force/collider parameter (vector components as
        "forces.0.g.1"), for sliders and sweeps."""
        rows = self.parameter_rows(lambda obj: obj.params)
        for k, emitter in enumerate(self.emitters):
            rows += emitter.tunable_rows(f"emitters.{k}")
        return rows

    def parameter_rows(self, params_of) -> list[tuple[str, float]]:
        """(path, value) of every force and collider parameter, each object's values read
        from `params_of(obj)` (a validated parameter model)."""
        rows = []
        for key, objects in (("forces", self.forces), ("colliders", self.colliders)):
            for k, obj in enumerate(objects):
                for name, value in params_of(obj).model_dump().items():
                    if isinstance(value, (list, tuple)):
                        rows += [(f"{key}.{k}.{name}.{c}", float(x)) for c, x in enumerate(value)]
                    else:
                        rows.append((f"{key}.{k}.{name}", float(value)))
        return rows

    # -- running ------------------------------------------------------------------
    def positions(self) -> np.ndarray:
        return self._values("x")

    def velocities(self) -> np.ndarray:
        return self._values("v")

    def _values(self, name: str) -> np.ndarray:
        """One recorded attribute's current values copied off the device ("x", "v", "alive", ...);
        refused once closed (the fields are freed: reading them would crash the process)."""
        self._usable()
        return self.state.values(name)

    def step(self, count: int = 1, every: int = 0) -> list[tuple[int, dict]]:
        """Advance `count` steps; return the frames recorded at multiples of
        `every`. Raises SimulationBlowUp (with `.frames`, the good ones) if the
        watchdog fired."""
        self._usable()
        for name, value in (("count", count), ("every", every)):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        frames = []
        if count > 0 and self.stats.compile_s == 0.0:
            # The first step includes JIT compilation: time it on its own.
            t0 = time.perf_counter()
            frames += self._advance(1, every)
            self.stats.compile_s = time.perf_counter() - t0
            count -= 1
        t0 = time.perf_counter()
        try:
            frames += self._advance(count, every)
        except SimulationBlowUp as err:
            err.frames = frames + err.frames  # the compile step's frame is a good one too
            raise
        finally:
            self.stats.step_s += time.perf_counter() - t0
        self.stats.steps = self.step_count
        return frames

    def _advance(self, count: int, every: int) -> list[tuple[int, dict]]:
        frames = self.system.advance(self.step_count, count, every)
        self.step_count += count
        bad = self.system.blow_up()
        if bad is not None:
            step, particle, kind = bad
            what = ("is not finite (NaN or inf in position or velocity)" if kind == "nonfinite" else
                    f"left the position limit |x| <= {self.system.position_limit:g} m (simulation.position_limit)")
            if not self.system.serial:
                what += f" (seen at a watchdog check; they run every {WATCH_EVERY} steps)"
            err = SimulationBlowUp(step + 1, particle, what, HINT)
            err.frames = [(k, f) for k, f in frames if k <= step]
            raise err
        self._check_pools(frames)
        return frames

    def _check_pools(self, frames) -> None:
        """Warn once when an emitter's pool first overflows; stop the run if its policy is "error"."""
        for k, emitter in enumerate(self.emitters):
            tick = emitter.first_full[None]
            if tick < 0 or k in self._pools_full:
                continue
            self._pools_full.add(k)
            step = tick // self.system.substeps
            spec = emitter.params
            if spec.overflow == "error":
                err = PoolOverflow(step + 1, f"emitters.{k}", spec.capacity, self.time_at(step + 1))
                err.frames = [(s, f) for s, f in frames if s <= step]
                raise err
            what = "births are dropped" if spec.overflow == "drop_new" else "the oldest particles are killed to make room"
            warnings.warn(SceneWarning(("emitters", k), f"the pool of {spec.capacity:,} slots is full at t = "
                                                        f"{self.time_at(step + 1):.4g} s: {what} (overflow = "
                                                        f"\"{spec.overflow}\"; raise capacity to keep them)"),
                          stacklevel=3)

    def emitter_report(self) -> list[str]:
        """One line per emitter: particles born, dropped (or killed early) and alive now."""
        self._usable()
        lines = []
        for k, emitter in enumerate(self.emitters):
            c = emitter.counts()
            alive = int(self.state.values("alive")[emitter.offset: emitter.offset + emitter.capacity].sum())
            lost = "killed early to make room" if emitter.params.overflow == "kill_oldest" else "dropped (pool full)"
            lines.append(f"emitters.{k}: {c['born']:,} born, {c['dropped']:,} {lost}, {alive:,} of "
                         f"{emitter.capacity:,} slots alive at the end")
        return lines

    def header_static(self) -> dict:
        """What a trajectory of this simulation stores once (the Model's header, io/header.py),
        without colour and radius when every frame records them."""
        return self.model.header.to_static(self.state.frame_keys)

    def snapshot(self) -> dict[str, np.ndarray]:
        """The recorded frame now, copied off the device: x, v, alive and what record.py adds."""
        self._usable()
        return self.system.snapshot()

    def file_frame(self, frame: dict) -> dict:
        """A frame as a trajectory file stores it: with `unwrapped` = x + image · L (n, 3) [m] when
        [output] unwrapped asks (image counts are recorded whenever a periodic box wraps)."""
        if not self.scene.output.unwrapped:
            return frame
        x = PeriodicWrap.unwrapped(frame["x"], frame.get("image"), self.scene.simulation.box.size)
        return {**frame, "unwrapped": x.astype(np.asarray(frame["x"]).dtype)}

    def record(self, path, steps: int | None = None, every: int | None = None) -> int:
        """Run `steps` (default: the scene's) and stream a frame every `every` steps (default
        Scene.record_every(): [output] every, else one per video frame; and the first and last)
        to a trajectory file, .h5 (written frame by frame: memory stays flat) or .npz (kept until
        the end). Returns the frames written.
        On a watchdog stop or Ctrl-C the file is closed with the frames so far."""
        from ..io import check_output, open_writer

        self._usable()
        steps = self.scene.simulation.step_count() if steps is None else steps
        every = self.scene.record_every() if every is None else every
        plan = RunPlan(steps, record_every=every)
        check_output(path, "trajectory")
        with open_writer(path, self.header_static()) as writer:
            execute(self, plan,
                    on_frame=lambda k, frame, record, film: writer.add(self.time_at(k), self.file_frame(frame)))
        return writer.frames

    def run(self, steps: int | None = None, every: int | None = None, on_frame=None,
            keep_every: int | None = None) -> Trajectory:
        """Run `steps` (default: the scene's) and return the frames in memory.

        A frame is taken every `every` steps (default Scene.record_every(): [output] every,
        else one per video frame) and after the last
        step; each goes to `on_frame(step, frame)` and, when its step is a multiple of
        `keep_every` (default `every`; 0 keeps only frame 0) or is the last, into the
        returned Trajectory. A run whose kept frames would not fit in half the available
        memory is refused: record fewer frames, or stream them to a file
        (`taichi-particles run --dump traj.h5`). On a watchdog stop the SimulationBlowUp
        carries `.trajectory` with every good frame kept so far."""
        self._usable()
        steps = self.scene.simulation.step_count() if steps is None else steps
        every = self.scene.record_every() if every is None else every
        keep_every = every if keep_every is None else keep_every
        for name, value in (("steps", steps), ("every", every), ("keep_every", keep_every)):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < (1 if name == "every" else 0):
                raise ValueError(f"{name} must be an integer >= {1 if name == 'every' else 0}, got {value!r}")
        kept = (steps // keep_every + 2) if keep_every else 1
        need, budget = kept * self.state.frame_bytes(), available_memory() // 2
        if need > budget:
            raise MemoryError(f"keeping {kept:,} frames of {self.state.n:,} particles in memory needs "
                              f"{need / 2**30:.1f} GiB (half the available memory is {budget / 2**30:.1f} GiB): "
                              f"keep fewer frames (keep_every) or stream them to a .h5 file")
        traj = Trajectory(self.header_static())
        start = self.step_count
        end = start + steps

        def take(k: int, frame: dict, record: bool, film: bool) -> None:
            if k == start or (keep_every and (k % keep_every == 0 or k == end)):
                traj.add(self.time_at(k), frame)
            if on_frame is not None:
                on_frame(k, frame)

        try:
            execute(self, RunPlan(steps, record_every=every), on_frame=take)
        except SimulationBlowUp as err:
            err.trajectory = traj
            raise
        return traj
