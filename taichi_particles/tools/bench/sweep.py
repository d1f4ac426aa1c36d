"""Sweep throughput: runs per minute for V variants of one cloth (drag k_d swept), three ways.

1. separate runs, a new Simulation each (builds its fields and compiles its kernels, the offline
   cache warm after the first);
2. separate runs reusing one Simulation (`reset()` + `set_param`: compiled once);
3. one BatchedSimulation of V worlds (`set_param(..., world=w)`; one launch steps them all,
   in parallel over the worlds, each world's steps in a row while its data stay in cache).

runs/min = 60 · V / (wall seconds for all V runs, building and compiling included); the
first build's compile (the first step) is reported apart. Every way runs the same steps; the
batched worlds are checked to equal the separate runs bit for bit. Goals: batched ≥ 20× (1)
(the issue's), and batched at least as fast as (2).
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from ... import runtime
from ...engine.batch import BatchedSimulation
from ...engine.simulation import Simulation
from ...scene import Scene
from . import git_revision, machine_line, write_result

GOAL = 20.0
"""batched runs/min over separate runs that rebuild (the issue's goal)"""


def cloth_scene(dim: int = 32, steps: int = 200) -> Scene:
    """A dim × dim cloth (1,024 particles at 32, ~5,800 springs) hanging from its top corners,
    gravity and drag (forces.1.kd, the swept tunable), dt = 1 ms."""
    scene = Scene.create(dt=1e-3, steps=steps)
    scene.add_cloth(resolution=[dim, dim], spacing=1.0 / dim, stretch={"ks": 400.0, "kd": 0.4},
                    shear={"ks": 100.0, "kd": 0.1}, bend={"ks": 20.0, "kd": 0.02}, pinned="top_corners", mass=0.01)
    scene.add_force("gravity")
    scene.add_force("drag", kd=0.0)
    return scene


def drag_values(variants: int) -> list[float]:
    """k_d [N·s/m] of each variant: evenly from 0 to 0.01."""
    return [float(k) for k in np.linspace(0.0, 0.01, variants)]


def rebuilding(scene, values, steps):
    """(seconds, final positions per variant): a new Simulation per variant."""
    t0, out = time.perf_counter(), []
    for kd in values:
        sim = Simulation(scene)
        sim.set_param("forces.1.kd", kd)
        sim.step(steps)
        out.append(sim.positions())
    return time.perf_counter() - t0, out


def reusing(sim, values, steps):
    """(seconds, final positions per variant): one Simulation, reset + set_param per variant."""
    t0, out = time.perf_counter(), []
    for kd in values:
        sim.reset()
        sim.set_param("forces.1.kd", kd)
        sim.step(steps)
        out.append(sim.positions())
    return time.perf_counter() - t0, out


def batched(sim, values, steps):
    """(seconds, final positions (V, n, 3)): every variant a world of one BatchedSimulation."""
    t0 = time.perf_counter()
    sim.reset()
    for w, kd in enumerate(values):
        sim.set_param("forces.1.kd", kd, world=w)
    sim.step(steps)
    return time.perf_counter() - t0, sim.positions()


def measure(variants: int = 100, dim: int = 32, steps: int = 200, repeats: int = 3, rebuild_runs: int | None = None):
    """Median seconds of each way (the rebuilding way timed on `rebuild_runs` variants and
    scaled to V: each of its runs costs the same), compile and build times, and whether the
    worlds equal the separate runs bit for bit."""
    runtime.init("cpu")
    scene = cloth_scene(dim, steps)
    values = drag_values(variants)
    rebuild_runs = min(variants, rebuild_runs or variants)
    t0 = time.perf_counter()
    single = Simulation(scene)
    build_single = time.perf_counter() - t0
    single.step(1)  # compile
    compile_single = single.stats.compile_s
    t0 = time.perf_counter()
    batch = BatchedSimulation(scene, worlds=variants)
    build_batch = time.perf_counter() - t0
    batch.step(1)
    compile_batch = batch.stats.compile_s
    times = {"rebuild": [], "reuse": [], "batched": []}
    equal = True
    for _ in range(repeats):
        seconds, _ = rebuilding(scene, values[:rebuild_runs], steps)
        times["rebuild"].append(seconds * variants / rebuild_runs)
        seconds, separate = reusing(single, values, steps)
        times["reuse"].append(seconds)
        seconds, worlds = batched(batch, values, steps)
        times["batched"].append(seconds)
        equal = equal and all(np.array_equal(worlds[w], separate[w]) for w in range(variants))
    medians = {k: statistics.median(v) for k, v in times.items()}
    return {"variants": variants, "particles": batch.world_size, "springs": batch.spring_count, "steps": steps,
            "seconds": medians, "runs_per_min": {k: 60.0 * variants / s for k, s in medians.items()},
            "build_s": {"single": build_single, "batched": build_batch},
            "compile_s": {"single": compile_single, "batched": compile_batch},
            "serial": {"single": single.system.serial, "batched": batch.system.serial},
            "by_world": batch.system.by_world,
            "rebuild_runs": rebuild_runs, "equal": equal, "repeats": repeats}


def table(r: dict) -> str:
    rpm, sec = r["runs_per_min"], r["seconds"]
    ratio = rpm["batched"] / rpm["rebuild"]
    lines = [f"# bench sweep: {r['variants']} variants of a {r['particles']:,}-particle cloth "
             f"({r['springs']:,} springs, {r['steps']} steps each, drag k_d swept)", "",
             f"{machine_line()}, git {git_revision()}; medians of {r['repeats']} repeats", "",
             "| way | seconds for all variants | runs / min | × rebuilding | runs / min, building once included |",
             "|---|---:|---:|---:|---:|"]
    names = {"rebuild": f"separate runs, new Simulation each (timed on {r['rebuild_runs']}, scaled)",
             "reuse": "separate runs, one Simulation (reset + set_param)",
             "batched": f"one BatchedSimulation of {r['variants']} worlds"}
    once = {"rebuild": 0.0, "reuse": r["build_s"]["single"] + r["compile_s"]["single"],
            "batched": r["build_s"]["batched"] + r["compile_s"]["batched"]}
    for key, name in names.items():
        lines.append(f"| {name} | {sec[key]:.2f} | {rpm[key]:,.0f} | {rpm[key] / rpm['rebuild']:.1f} | "
                     f"{60.0 * r['variants'] / (sec[key] + once[key]):,.0f} |")
    lines += ["", f"Building: one Simulation {r['build_s']['single']:.2f} s, the BatchedSimulation "
                  f"{r['build_s']['batched']:.2f} s (only in the last column); first step (JIT) "
                  f"{r['compile_s']['single']:.2f} s / {r['compile_s']['batched']:.2f} s. Serial path: "
                  f"single {r['serial']['single']}, batched {r['serial']['batched']} (one world at a time, "
                  f"parallel over the worlds: {r.get('by_world', False)}).",
              f"Worlds equal the separate runs bit for bit: {r['equal']}. Goal batched ≥ {GOAL:.0f}× rebuilding: "
              f"{ratio:.1f}× ({'met' if ratio >= GOAL else 'missed'}). Batched against reusing one Simulation: "
              f"{sec['reuse'] / sec['batched']:.2f}× as fast ({'met' if sec['batched'] <= sec['reuse'] else 'missed'})."]
    return "\n".join(lines) + "\n"


def main(args) -> int:
    quick = getattr(args, "quick", False)
    repeats = 1 if quick else getattr(args, "repeats", 3)
    r = (measure(variants=4, dim=8, steps=20, repeats=1) if quick
         else measure(variants=100, dim=32, steps=200, repeats=min(repeats, 3), rebuild_runs=10))
    write_result(args.out, "sweep.md", table(r))
    return 0
