"""Simulation: builds Model, State and ParticleSystem from a Scene and runs it."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from . import runtime
from .errors import SimulationBlowUp
from .fields import FieldArena, adopt, reap
from .forces import build_springs
from .integrators import INTEGRATORS
from .model import Model
from .scene.schema import Scene, validated
from .state import State
from .system import WATCH_EVERY, ParticleSystem
from .trajectory import Trajectory

HINT = "try a smaller dt, more substeps, or a more stable integrator (symplectic_euler, verlet, rk4)"


def initial_arrays(scene: Scene) -> dict[str, np.ndarray]:
    """Concatenate the particle groups (in file order) into float64 numpy arrays."""
    rng = np.random.default_rng(scene.simulation.seed)
    parts = {k: [] for k in ("x", "v", "mass", "pinned", "lifespan", "color", "radius")}
    for g in scene.particles:
        n = g.size
        if g.position is not None:
            x = np.asarray(g.position, dtype=np.float64)
        else:
            lo, hi = np.asarray(g.box, dtype=np.float64)
            x = lo + (hi - lo) * rng.random((n, 3))
        pinned = np.zeros(n, dtype=bool)
        pinned[list(g.pinned)] = True
        v = np.broadcast_to(np.asarray(g.velocity, dtype=np.float64), (n, 3)).copy()
        v[pinned] = 0.0
        parts["x"].append(x)
        parts["v"].append(v)
        parts["mass"].append(np.broadcast_to(np.asarray(g.mass, dtype=np.float64), (n,)))
        parts["pinned"].append(pinned)
        parts["lifespan"].append(np.full(n, math.inf if g.lifespan is None else g.lifespan))
        parts["color"].append(np.broadcast_to(np.asarray(g.color, dtype=np.float64), (n, 3)))
        parts["radius"].append(np.full(n, g.radius))
    empty = {"x": (0, 3), "v": (0, 3), "color": (0, 3)}
    return {k: np.concatenate(v) if v else np.zeros(empty.get(k, (0,))) for k, v in parts.items()}


@dataclass
class RunStats:
    """Steps taken, and seconds spent compiling (the first step) and stepping."""

    steps: int = 0
    compile_s: float = 0.0
    step_s: float = 0.0


class Simulation:
    """A scene made runnable. `Simulation(scene).run()` returns a Trajectory.

    Building validates the scene again through `Scene.model_validate`, so a
    scene built in code passes exactly the checks a scene file does.
    """

    def __init__(self, scene: Scene):
        self.scene = scene = validated(Scene, scene.model_dump(exclude_none=True))
        sim = scene.simulation
        runtime.init(sim.arch)
        real = runtime.real_type(sim.precision)
        arrays = initial_arrays(scene)
        n = len(arrays["mass"])
        reap()  # free the fields of simulations that are gone (a safe moment: nothing is compiling)
        self.arena = FieldArena()
        self.state = State(n, real, self.arena)
        self.forces = [cls(params, real, self.arena) for cls, params in scene.typed_params("forces")]
        self.colliders = [cls(params, real, self.arena) for cls, params in scene.typed_params("colliders")]
        self.springs = build_springs(scene, arrays["x"], real, self.arena)
        self.model = Model(arrays["mass"], arrays["pinned"], real, self.forces, self.springs, self.colliders,
                           sim.dt, bool(np.isfinite(arrays["lifespan"]).any()), sim.position_limit, self.arena)
        self.integrator = INTEGRATORS[sim.integrator](self.state, self.arena)
        self.system = ParticleSystem(self.model, self.state, self.integrator, self.arena, sim.arch)
        self.arena.finalize()  # every field exists: allocate them as one SNode tree
        adopt(self, self.arena)
        for part in [*self.forces, *self.colliders, self.model] + ([self.springs] if self.springs else []):
            part.upload()
        self.model.substeps = self.resolve_substeps(sim.substeps)
        self.arrays = arrays
        self.stats = RunStats()
        self.reset()

    def close(self) -> None:
        """Free this simulation's fields (its SNode tree); it is unusable afterwards."""
        self.arena.destroy()

    # -- parameters ---------------------------------------------------------------
    @property
    def dt(self) -> float:
        return self.scene.simulation.dt

    @property
    def time(self) -> float:
        """Simulated time [s], from the integer step count (never accumulated)."""
        return self.step_count * self.dt

    def set_dt(self, dt: float) -> None:
        """Change the time step [s] (a kernel argument: no recompile)."""
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
        self.model.dt = float(dt)
        self.scene.simulation.dt = float(dt)

    def reset(self) -> None:
        """Back to the initial state (same compiled kernels)."""
        a = self.arrays
        self.state.load(a["x"], a["v"], a["lifespan"], a["color"], a["radius"])
        self.system.reset_watchdog()
        self.step_count = 0

    def resolve_substeps(self, substeps) -> int:
        """An integer substep count; "auto" asks the stable-step estimate."""
        if substeps != "auto":
            return int(substeps)
        from .stability import stable_dt_for, substeps_for

        return substeps_for(self.dt, stable_dt_for(self))

    def set_param(self, path: str, value) -> None:
        """Change a tunable parameter without recompiling: ("forces.1.kd", 0.3),
        ("forces.0.g", [0, -1.6, 0]) or one component, ("forces.0.g.1", -1.6)."""
        key, index, name, *component = path.split(".")
        owner = {"forces": self.forces, "colliders": self.colliders}[key][int(index)]
        if component:
            vector = list(getattr(owner.params, name))
            vector[int(component[0])] = value
            value = vector
        owner.set(name, value)

    def tunables(self) -> list[tuple[str, float]]:
        """(path, value) for every force/collider parameter (vector components as
        "forces.0.g.1"), for sliders and sweeps."""
        rows = []
        for key, objects in (("forces", self.forces), ("colliders", self.colliders)):
            for k, obj in enumerate(objects):
                for name, value in obj.params.model_dump().items():
                    if isinstance(value, (list, tuple)):
                        rows += [(f"{key}.{k}.{name}.{c}", float(x)) for c, x in enumerate(value)]
                    else:
                        rows.append((f"{key}.{k}.{name}", float(value)))
        return rows

    # -- running ------------------------------------------------------------------
    def positions(self) -> np.ndarray:
        return self.state.x.to_numpy()

    def velocities(self) -> np.ndarray:
        return self.state.v.to_numpy()

    def step(self, count: int = 1, every: int = 0) -> list[tuple[int, dict]]:
        """Advance `count` steps; return the frames recorded at multiples of
        `every`. Raises SimulationBlowUp (with `.frames`, the good ones) if the
        watchdog fired."""
        frames = []
        if count > 0 and self.stats.compile_s == 0.0:
            # The first step includes JIT compilation: time it on its own.
            t0 = time.perf_counter()
            frames += self._advance(1, every)
            self.stats.compile_s = time.perf_counter() - t0
            count -= 1
        t0 = time.perf_counter()
        frames += self._advance(count, every)
        self.stats.step_s += time.perf_counter() - t0
        self.stats.steps = self.step_count
        return frames

    def _advance(self, count: int, every: int) -> list[tuple[int, dict]]:
        frames = self.system.advance(self.step_count, count, every)
        self.step_count += count
        bad = self.system.blow_up()
        if bad is not None:
            step, particle, kind = bad
            what = ("is not finite (NaN or inf)" if kind == "nonfinite" else
                    f"left the position limit |x| <= {self.model.position_limit:g} m (simulation.position_limit)")
            if not self.system.serial:
                what += f" (seen at a watchdog check; they run every {WATCH_EVERY} steps)"
            err = SimulationBlowUp(step + 1, particle, what, HINT)
            err.frames = [(k, f) for k, f in frames if k <= step]
            raise err
        return frames

    def snapshot(self) -> dict[str, np.ndarray]:
        return self.system.snapshot()

    def run(self, steps: int | None = None, every: int | None = None, on_frame=None,
            keep_every: int | None = None) -> Trajectory:
        """Run `steps` (default: the scene's). A frame is taken every `every`
        steps (default output.every) and after the last step; each goes to
        `on_frame(step, frame)` and, when its step is a multiple of `keep_every`
        (default `every`; 0 keeps only frame 0) or is the last, into the
        returned Trajectory. On a watchdog stop the SimulationBlowUp carries
        `.trajectory` with every good frame kept so far."""
        steps = self.scene.simulation.step_count() if steps is None else steps
        every = every or self.scene.output.every
        keep_every = every if keep_every is None else keep_every
        traj = Trajectory.start(self)
        end = self.step_count + steps

        def take(k: int, frame: dict) -> None:
            if (keep_every and (k % keep_every == 0 or k == end)) or k == start:
                traj.add(k * self.dt, frame)
            if on_frame is not None:
                on_frame(k, frame)

        start = self.step_count
        take(start, self.snapshot())
        # steps between watchdog reads: a history buffer's worth (serial), else
        # every frame or every WATCH_EVERY steps, whichever is longer
        chunk = every * self.system.history_frames if self.system.serial else every * max(1, WATCH_EVERY // every)
        try:
            while self.step_count < end:
                for k, frame in self.step(min(chunk, end - self.step_count), every):
                    take(k, frame)
            if steps and self.step_count % every:
                take(self.step_count, self.snapshot())
        except SimulationBlowUp as err:
            for k, frame in err.frames:
                take(k, frame)
            err.trajectory = traj
            raise
        return traj
