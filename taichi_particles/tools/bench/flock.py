"""`taichi-particles bench flock`: boids per second on this machine, the whole command and its step.

The workload: N agents of one [[flock]] (the default rules: separation 0.5 m, alignment and cohesion
1.5 m, view 270°) in a periodic cube at one agent per m³, from random headings at 1–2 m/s,
dt = 1/30 s, float32. Timed two ways, side by side in one run:

- **run**: the whole `taichi-particles run` command in a new process (JIT from the offline cache),
  wall of a run of 10 + K steps minus wall of a run of 10 steps, over K (K: about 3 M agent-steps,
  100 to 2,000 steps; --steps sets the least);
- **step**: `Simulation.step(K)` in this process after 10 warm-up steps (compiled), over K.

Medians of ⌈repeats / 2⌉ rounds. The steps are the first 10 … 10 + K of a flock forming from random
headings: as it flocks it packs to the separation's spacing (about 0.4 m), so later steps see more
neighbours (the table gives the neighbour lists' size and how often they were rebuilt).
Goal (issue 24): 100,000 boids at ≥ 60 steps per second; cost per boid-step within 1.5× from 1,000 to 1,000,000.
"""
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import machine_line, write_csv, write_result

SIZES, QUICK_SIZES = (1_000, 10_000, 100_000), (1_000, 10_000)
SHORT = 10
EXTRA, QUICK_EXTRA = 100, 30
GOAL_N, GOAL_RATE = 100_000, 60.0


def scene_text(n: int, steps: int) -> str:
    """The benchmark's scene file for n agents and `steps` steps."""
    edge = n ** (1 / 3)
    return (f"[simulation]\ndt = {1 / 30!r}\nsteps = {steps}\nbox = {{ lo = [0, 0, 0], hi = [{edge!r}, {edge!r}, {edge!r}] }}\n\n"
            f"[[flock]]\ncount = {n}\nbox = [[0, 0, 0], [{edge!r}, {edge!r}, {edge!r}]]\nspeed = [1.0, 2.0]\n"
            "max_speed = 2.0\nmin_speed = 0.5\n")


def scene_file(tmp: Path, n: int, steps: int) -> Path:
    """The benchmark's scene for n agents and `steps` steps, written into the folder tmp."""
    path = tmp / f"flock_{n}_{steps}.toml"
    if not path.exists():
        path.write_text(scene_text(n, steps))
    return path


def whole_command(tmp: Path, n: int, steps: int) -> tuple[float, str]:
    """Wall [s] of `taichi-particles run` on the scene, and its neighbour line."""
    path = scene_file(tmp, n, steps)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "taichi_particles", "run", str(path)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"taichi-particles run failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    line = re.search(r"neighbours: .*", done.stdout)
    return wall, line.group(0) if line else ""


def in_process(tmp: Path, n: int, extra: int) -> float:
    """Seconds per step of Simulation.step after SHORT compiled warm-up steps."""
    from ...engine.simulation import Simulation
    from ...scene.loader import load_scene

    sim = Simulation(load_scene(scene_file(tmp, n, SHORT + extra)), tunable=False)
    sim.step(SHORT)
    t0 = time.perf_counter()
    sim.step(extra)
    per = (time.perf_counter() - t0) / extra
    sim.close()
    return per


def extra_steps(n: int, base: int) -> int:
    """The long run's extra steps for n agents: about 3 M agent-steps (seconds of work, well above a
    process start's noise), from `base` to 20 · base."""
    return max(base, min(20 * base, round(3e6 / n)))


def bench_flock(sizes, base: int, rounds: int) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for n in sizes:
            extra = extra_steps(n, base)
            whole_command(tmp, n, SHORT)  # JIT into the offline cache, outside the timing
            runs, steps, line = [], [], ""
            for _ in range(rounds):
                long, line = whole_command(tmp, n, SHORT + extra)
                short, _ = whole_command(tmp, n, SHORT)
                runs.append((long - short) / extra)
                steps.append(in_process(tmp, n, extra))
            run, step = statistics.median(runs), statistics.median(steps)
            rows.append({"agents": n, "steps": f"{SHORT + extra} − {SHORT}", "run_ms_per_step": run * 1e3,
                         "step_ms_per_step": step * 1e3, "steps_per_s": 1 / step, "ns_per_agent_step": step / n * 1e9,
                         "rounds": rounds, "neighbours": line})
            print(f"{n} agents: run {run * 1e3:.2f} ms/step, step {step * 1e3:.2f} ms/step", flush=True)
    return rows


def markdown(rows: list[dict], note: str) -> str:
    lines = ["# bench flock", "", f"Machine: {machine_line()} {note}", "",
             "| agents | steps timed | whole `run` [ms/step] | `Simulation.step` [ms/step] | steps/s | ns per agent-step |",
             "|---:|---|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['agents']:,} | {r['steps']} | {r['run_ms_per_step']:.2f} | {r['step_ms_per_step']:.2f} | "
                     f"{r['steps_per_s']:.1f} | {r['ns_per_agent_step']:.0f} |")
    lines += ["", "Neighbour search (the last run of each size):", ""]
    lines += [f"- {r['agents']:,}: {r['neighbours']}" for r in rows]
    per = [r["ns_per_agent_step"] for r in rows]
    goal = next((r for r in rows if r["agents"] == GOAL_N), None)
    lines += ["", "Goals (issue 24):", ""]
    if goal is not None:
        met = "met" if goal["steps_per_s"] >= GOAL_RATE else "not met"
        lines.append(f"- {GOAL_N:,} boids at ≥ {GOAL_RATE:g} steps/s: {goal['steps_per_s']:.1f} steps/s ({met})")
    if len(per) > 1:
        spread = max(per) / min(per)
        lines.append(f"- cost per agent-step within 1.5× over {rows[0]['agents']:,}–{rows[-1]['agents']:,}: "
                     f"{spread:.2f}× ({'met' if spread <= 1.5 else 'not met'})")
    return "\n".join(lines) + "\n"


def main(args) -> int:
    from ... import runtime

    runtime.init("cpu")
    quick = getattr(args, "quick", False)
    repeats = getattr(args, "repeats", 7)
    particles = getattr(args, "particles", None)
    sizes = (particles,) if particles else (QUICK_SIZES if quick else SIZES)
    base = getattr(args, "steps", None) or (QUICK_EXTRA if quick else EXTRA)
    rounds = 1 if quick else max(1, (repeats + 1) // 2)
    rows = bench_flock(sizes, base, rounds)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "flock.csv", rows)
    threads = os.environ.get("TI_CPU_MAX_NUM_THREADS", "all")
    write_result(out, "flock.md", markdown(rows, f"(threads: {threads}; --repeats {repeats}{', --quick' if quick else ''})"))
    return 0
