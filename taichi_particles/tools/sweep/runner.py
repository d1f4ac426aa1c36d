"""A parameter sweep: plan the combinations, run them (here, on N processes or on Ray),
and write the manifest, the contact sheet and the plot.

Runs that change only tunables reuse the compiled kernels: combinations are grouped by
their structural values (paths `Simulation.set_param` refuses: particle counts, dt, the
integrator, springs, ...); a group builds one Simulation and each combination is
`reset()` then `set_param(path, value)` (worker.py). Each structural value gets its own
Simulation, built from the overridden scene.
"""
from __future__ import annotations

import math
import shutil
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...io.paths import writable_folder
from . import compiles, grid, manifest, metrics, sheet
from .worker import Task, Workspace, run_task


@dataclass
class Plan:
    scene_path: str
    axes: list
    combos: list
    scenes: list
    """the validated Scene of each combination"""
    tunable: set
    """swept paths that set_param accepts for every value (no recompiling)"""
    probe: object = None
    """the Simulation of the scene that tried them (None: no path could be tunable)"""
    groups: list = field(default_factory=list)
    """[[combination index, ...]] sharing their structural values, in first-index order"""


@dataclass
class SweepStats:
    runs: int = 0
    ok: int = 0
    blew_up: int = 0
    error: int = 0
    compiles: int = 0
    """Taichi kernel compilations of the whole sweep, in every process (compiles.py)"""
    simulations: int = 0
    """Simulations built to run it (one per group and process; the planning probe not counted)"""
    wall_s: float = 0.0


@dataclass
class Sweep:
    rows: list
    """the manifest rows, in combination order"""
    results: dict
    """{combination index: RunResult}"""
    stats: SweepStats
    files: list
    status: int = 0
    """0, or 130 / 143 when interrupted (the manifest has the rows done so far)"""


def tunable_paths(scene, axes) -> tuple[set, object]:
    """(the swept paths a Simulation of `scene` accepts through set_param for every value,
    that probe Simulation or None); a serial tunable-only sweep runs on the probe."""
    from ...engine.simulation import Simulation
    from ...errors import ParameterError

    candidates = [a for a in axes if a.path.split(".")[0] in ("forces", "colliders", "emitters")]
    if not candidates:
        return set(), None
    probe, found = Simulation(scene), set()
    for axis in candidates:
        try:
            for value in axis.values:
                probe.set_param(axis.path, value)
            found.add(axis.path)
        except ParameterError:
            pass
    return found, probe


def make_plan(scene_path, grid_options: list[str], overrides=()) -> Plan:
    """Parse, expand and validate the grid, and group the combinations (SceneError on bad input)."""
    from ...scene import load_scene

    axes = grid.parse_grid(grid_options)
    combos = grid.expand(axes)
    scenes = grid.validate(scene_path, combos, overrides)
    tunable, probe = tunable_paths(load_scene(scene_path, overrides), axes)
    plan = Plan(str(scene_path), axes, combos, scenes, tunable, probe)
    keys: dict[tuple, list] = {}
    for combo in combos:
        key = tuple(grid.show(v) for p, v in combo.values.items() if p not in tunable)
        keys.setdefault(key, []).append(combo.index)
    plan.groups = list(keys.values())
    return plan


def make_tasks(plan: Plan, parallel: int, sweep_id: str, **options) -> list[Task]:
    """Each group's combinations in at most `parallel` tasks of consecutive combinations."""
    tasks = []
    for g, members in enumerate(plan.groups):
        size = math.ceil(len(members) / max(1, min(parallel, len(members))))
        scene = plan.scenes[members[0]].model_dump(exclude_none=True)
        for start in range(0, len(members), size):
            runs = [(i, [(p, v) for p, v in plan.combos[i].values.items() if p in plan.tunable])
                    for i in members[start:start + size]]
            tasks.append(Task(sweep_id, g, scene, runs, **options))
    return tasks


def serial(tasks, plan: Plan):
    """In this process; a tunable-only sweep runs on the planning probe (one Simulation in all)."""
    space = Workspace(tasks[0].sweep_id if tasks else "")
    if plan.probe is not None and len(plan.tunable) == len(plan.axes):
        space.ready[0] = plan.probe
    plan.probe = None
    try:
        for task in tasks:
            yield run_task(task, space)
    finally:
        space.close()


def processes(tasks, jobs: int):
    """--jobs N: N spawned processes; each inits Taichi once and keeps its group's Simulation."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))
    try:
        for future in as_completed([pool.submit(run_task, t) for t in tasks]):
            yield future.result()
    except BaseException:  # Ctrl-C, or the sweep stopped reading: end the workers this pool started
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


REACH_TIMEOUT_S = 5.0
"""how long --ray waits for a TCP answer from HOST:PORT before saying it cannot reach it"""


def reachable(address: str | None) -> None:
    """Raise ConnectionError at once when `address` ("HOST:PORT" or "ray://HOST:PORT") answers
    no TCP connection within REACH_TIMEOUT_S (Ray itself would wait minutes); "auto" and
    addresses without a port are left to Ray."""
    import socket

    host, _, port = (address or "").removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        return
    try:
        socket.create_connection((host, int(port)), timeout=REACH_TIMEOUT_S).close()
    except OSError as err:
        raise ConnectionError(f"no answer from {host}:{port} ({err.strerror or err})") from None


def ray_cpus(address: str | None) -> int:
    """Connect to the Ray cluster at `address` unless this process already is; its CPU count."""
    import ray

    if not ray.is_initialized():
        import logging

        reachable(address)
        ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def on_ray(tasks):
    """--ray ADDRESS: each task a Ray task returning its TaskResult (rows and tile frames)."""
    import ray

    remote = ray.remote(num_cpus=1)(run_task)
    pending = [remote.remote(t) for t in tasks]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        for ref in pending:
            ray.cancel(ref)


def package_version() -> str:
    from ... import __version__

    return __version__


def run_sweep(scene_path, grid_options, out_dir, steps=None, metric_names=None, jobs=1, ray_address=None,
              overrides=(), every=None, tile=(320, 180), renderer="software", quiet=False) -> Sweep:
    """Run every combination and write DIR/sweep.csv, DIR/sheet.mp4 (tile=None: none) and
    DIR/METRIC_vs_PATH.png (for the first of `metric_names`; without them, the one metrics.plot_metric
    picks for the scene: a metric whose value differs between the runs). `ray_address`: run on that Ray cluster
    ("auto": the one this machine's `ray start` made; a process that called ray.init uses it)."""
    from ... import runtime
    from ...io import Interrupted, interruptible

    t0 = time.perf_counter()
    runtime.init("cpu")
    compiles.install()
    before = compiles.compiles()
    names = metrics.check_names(metric_names or list(metrics.METRICS))
    plan = make_plan(scene_path, grid_options, overrides)
    out = Path(out_dir)
    writable_folder(out, "sweep", str(scene_path))
    # here and on --jobs: a task per combination (a row as each run ends; a process keeps its group's
    # Simulation between tasks, which come group by group); Ray: each group in at most one task per CPU
    parallel = ray_cpus(ray_address) if ray_address else len(plan.combos)
    tasks = make_tasks(plan, parallel, uuid.uuid4().hex, steps=steps, every=every, metrics=names,
                       tile=tile, renderer=renderer, arch=plan.scenes[0].simulation.arch)
    runner = on_ray(tasks) if ray_address else processes(tasks, jobs) if jobs > 1 else serial(tasks, plan)
    header = manifest.columns([a.path for a in plan.axes], names)
    rows, results, stats, status = {}, {}, SweepStats(), 0
    tiles_dir = Path(tempfile.mkdtemp(prefix=".tiles-", dir=out))
    frame_files, version = {}, package_version()
    try:
        with interruptible():
            for done in runner:
                stats.simulations += done.simulations
                stats.compiles += done.compiles if runner_is_remote(ray_address, jobs) else 0
                for result in done.runs:
                    combo = plan.combos[result.index]
                    results[result.index] = result
                    rows[result.index] = manifest.row(combo, plan.scenes[result.index].simulation.seed, version,
                                                      done.backend, result, names)
                    manifest.write(out / "sweep.csv", header, rows)
                    if result.frames is not None:
                        frame_files[result.index] = tiles_dir / f"{result.index:06d}.npy"
                        np.save(frame_files[result.index], result.frames)
                        result.frames = None
                    if result.status != "ok" and not quiet:
                        print(f"{scene_path}: combination {result.index} ({combo.label()}): {result.message}",
                              file=sys.stderr)
        files = [out / "sweep.csv"]
        if tile is not None and frame_files:
            labels = {c.index: c.label() + ("" if results[c.index].status == "ok" else f" ({results[c.index].status})")
                      for c in plan.combos}
            sheet.write_sheet(out / "sheet.mp4", frame_files, labels, (tile[1], tile[0]),
                              plan.scenes[0].render.fps)
            files.append(out / "sheet.mp4")
        shown = names[0] if metric_names else metrics.plot_metric(metrics.plot_order(plan.scenes[0]), names, results)
        files.append(sheet.write_plot(sheet.plot_path(out, shown, plan.axes[0].path), plan.axes, plan.combos,
                                      results, shown, metrics.known()[shown].unit, metrics.known()[shown].integer))
    except Interrupted as err:
        status, files = err.status, [out / "sweep.csv"]
        manifest.write(out / "sweep.csv", header, rows)
    finally:
        runner.close()  # an interrupted executor ends its workers / cancels its Ray tasks now
        shutil.rmtree(tiles_dir, ignore_errors=True)
    for result in results.values():
        stats.runs += 1
        setattr(stats, result.status, getattr(stats, result.status) + 1)
    stats.compiles += compiles.compiles() - before
    stats.wall_s = time.perf_counter() - t0
    return Sweep([rows[i] for i in sorted(rows)], results, stats, files, status)


def runner_is_remote(ray_address, jobs: int) -> bool:
    """Whether tasks ran in other processes (their compilations are not in this process's count)."""
    return bool(ray_address) or jobs > 1
