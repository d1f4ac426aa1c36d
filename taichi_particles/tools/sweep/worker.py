"""Running a sweep's tasks: one process (the sweep's own, a --jobs worker or a Ray worker).

A task is some combinations of one group: the group's scene (the structural overrides
applied) and, per combination, its tunable (path, value) pairs. The process builds the
group's Simulation once and, for each combination, calls `reset()` then `set_param`
(no recompiling), runs it, measures it and renders its frames as small tiles.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ...errors import SceneError
from . import compiles
from .metrics import RunRecord, known


@dataclass
class Task:
    """Combinations of one group, for one process."""

    sweep_id: str
    group: int
    scene: dict
    """the group's scene (Scene.model_dump of the structural overrides applied)"""
    runs: list
    """[(combination index, [(path, value), ...] tunables)]"""
    steps: int | None
    """steps per run; None: the scene's"""
    every: int | None
    """steps between the frames the metrics read; None: one per sheet frame (1 / (fps dt))"""
    metrics: list
    tile: tuple | None
    """(width, height) of a sheet tile [px]; None: no rendering"""
    renderer: str = "software"
    arch: str = "cpu"


@dataclass
class RunResult:
    """One combination's outcome: status "ok" | "blew_up" | "error", the metrics
    ({} unless ok), wall time [s], the tile frames (F, h, w, 3) uint8 (or None) and a message."""

    index: int
    status: str
    metrics: dict
    wall_s: float
    frames: np.ndarray | None = None
    message: str = ""


@dataclass
class TaskResult:
    runs: list
    compiles: int
    """kernel compilations this task caused in its process"""
    simulations: int
    """Simulations this task built"""
    backend: str = "cpu"


@dataclass
class Workspace:
    """What a process keeps between the tasks of one sweep: its group's Simulation. A task
    of another sweep lets it go (each sweep builds its own Simulations)."""

    sweep_id: str
    sims: dict = field(default_factory=dict)
    ready: dict = field(default_factory=dict)
    """group -> a Simulation already built for it (the planning probe of a tunable-only sweep)"""

    def close(self) -> None:
        """Let go of the simulations; their fields are freed at a later fields.reap()
        (destroying a field tree now would drop every compiled kernel)."""
        self.sims, self.ready = {}, {}


_renderers: dict = {}
"""(kind, width, height, shading) -> renderer: one per tile size and process, kept between
sweeps (a notebook's second sweep does not compile the renderer again)"""


_workspace: Workspace | None = None


def workspace(sweep_id: str) -> Workspace:
    """This process's Workspace for `sweep_id` (the previous sweep's is closed)."""
    global _workspace
    if _workspace is None or _workspace.sweep_id != sweep_id:
        if _workspace is not None:
            _workspace.close()
        _workspace = Workspace(sweep_id)
    return _workspace


def run_task(task: Task, space: Workspace | None = None) -> TaskResult:
    """Run a task's combinations in this process (initialising Taichi once)."""
    from ... import runtime

    arch = runtime.init(task.arch)
    compiles.install()
    space = space or workspace(task.sweep_id)
    before, built = compiles.compiles(), 0
    if task.group not in space.sims:
        space.sims.clear()  # tasks come group by group: keep one group's Simulation at a time
        try:
            space.sims[task.group] = group_simulation(task, space.ready.pop(task.group, None))
        except (SceneError, MemoryError) as err:  # e.g. too big for this process's memory
            runs = [RunResult(index, "error", {}, 0.0, None, str(err)) for index, _ in task.runs]
            return TaskResult(runs, compiles.compiles() - before, 0, arch)
        built = 1
    sim, meter_box, look = space.sims[task.group]
    renderer = None
    if task.tile is not None:
        renderer = tile_renderer(task, look)
    runs = [run_one(sim, meter_box, look, renderer, index, tunables, task) for index, tunables in task.runs]
    return TaskResult(runs, compiles.compiles() - before, built, arch)


def group_simulation(task: Task, sim=None):
    """(Simulation, [EnergyMeter or None], Look) for the task's group scene; `sim`: one built
    already (a scene differing from the group's in tunables only: each run sets them)."""
    from ...engine.simulation import Simulation
    from ...render.look import camera_for, look_for_simulation
    from ...scene.schema import Scene, validated

    sim = sim or Simulation(validated(Scene, task.scene))
    look = None
    if task.tile is not None:
        look = look_for_simulation(sim)
        w, h = task.tile
        look.spec = look.spec.model_copy(update={"width": w, "height": h})
        # one fixed camera for every combination of the group: tiles compare like for like
        look.camera = camera_for(look.spec, sim.arrays["x"], look.ground, look.framing)
    return sim, [None], look


def tile_renderer(task: Task, look):
    """This process's renderer for the task's tiles (made once per size and shading)."""
    from ...render import make_renderer
    from ...render.base import shading_options

    shading = shading_options(look.spec)
    key = (task.renderer, *task.tile, tuple(sorted(shading.items())))
    if key not in _renderers:
        _renderers[key], _ = make_renderer(task.renderer, *task.tile, **shading)
    return _renderers[key]


def cadence(sim, task: Task) -> tuple[int, int, int]:
    """(steps, metric frame every, sheet frame every) of a run of `sim`."""
    from ...render.movie import steps_per_frame

    steps = sim.scene.simulation.step_count() if task.steps is None else task.steps
    film = steps_per_frame(sim.scene.render, sim.dt)
    return steps, task.every or film, film if task.tile is not None else 0


def run_one(sim, meter_box, look, renderer, index: int, tunables, task: Task) -> RunResult:
    """Reset, set the tunables, run, measure: one combination."""
    from ...engine.plan import RunPlan, execute
    from ...errors import SimulationBlowUp
    from ...render.draw import draw_frame

    t0 = time.perf_counter()
    steps, every, film_every = cadence(sim, task)
    record, images = RunRecord(sim=sim, meter=meter_box[0]), []

    def on_frame(k, frame, wanted, film):
        if wanted:
            record.frames.append((k, {name: np.array(frame[name]) for name in ("x", "v", "alive")}))
        if film and renderer is not None:
            images.append(draw_frame(renderer, look, frame))

    status, message, values = "ok", "", {}
    try:
        sim.reset()
        if sim.integrator.iterative:
            sim.integrator.reset_counts()  # the cloth_cost metric counts this run's CG iterations
        for path, value in tunables:
            sim.set_param(path, value)
        execute(sim, RunPlan(steps, record_every=every, movie_every=film_every), on_frame=on_frame)
        measures = known()
        values = {name: measures[name].function(record) for name in task.metrics}
        meter_box[0] = record.meter
    except SimulationBlowUp as err:
        status, message = "blew_up", str(err)
    except (ArithmeticError, ValueError, RuntimeError) as err:
        status, message = "error", f"{type(err).__name__}: {err}"
    frames = np.stack(images) if images else None
    return RunResult(index, status, values, time.perf_counter() - t0, frames, message)
