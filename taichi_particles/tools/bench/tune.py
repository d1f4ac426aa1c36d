"""Tune convergence: trials until `tune` (Optuna TPE) meets its goals, against the runs a grid
sweep of the same resolution needs.

Two problems: the ball launched straight up (1 parameter, the launch speed in [1, 20] m/s, goal a
2 m peak: v* = √(2 g · 2) = 6.264 m/s) and the fountain demo's jet (2 parameters, rate in
[500, 4000] /s and speed in [2, 8] m/s, goals 2,000 living drops and a 1.5 m peak). A trial
*meets* the goals when every goal's relative error is within the tolerance (ball 2 % of the
peak, which is 1 % of the speed since h ∝ v²; fountain 5 % each). The grid of the same
resolution is the coarsest grid sure to hold a point within the tolerance: along each parameter,
spacing 2 δ with δ the parameter's tolerance at the answer (δv = v* · tol / 2 for h ∝ v²,
δrate = rate* · tol for alive ∝ rate), so (HI − LO) / 2δ + 1 points per axis, their product in all.
TPE's trials are the first trial that meets the goals, over several sampler seeds (median and worst).
"""
from __future__ import annotations

import importlib.util
import math
import statistics
import tempfile
from pathlib import Path

from ...errors import OptionError
from . import git_revision, machine_line, write_result

GOAL = 10.0
"""grid runs over TPE's median trials to meet the goals (the issue's ≥ 10× fewer)"""
G = 9.81


def ball_scene() -> str:
    """A ball emitted straight up at y = 0 (f64, dt = 1 ms, 2.2 s: the apex of 20 m/s is inside)."""
    return """[simulation]
dt = 0.001
duration = 2.2
integrator = "symplectic_euler"
precision = "f64"
seed = 1

[[emitters]]
capacity = 1
bursts = [{ time = 0.0, count = 1 }]
speed = 5.0
lifespan = 10.0

[[forces]]
type = "gravity"
g = [0, -9.81, 0]
"""


def fountain_scene():
    """The fountain demo's jet (demos/fountain.py build(small=True)), run 2.5 s."""
    path = Path(__file__).resolve().parents[3] / "demos" / "fountain.py"
    if not path.is_file():
        raise OptionError(("bench tune",), f"needs the repository's demos/fountain.py (not found at {path})")
    spec = importlib.util.spec_from_file_location("fountain_demo", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    scene = module.build(small=True)
    scene.simulation.duration = 2.5
    return scene


def problems(folder: Path) -> list[dict]:
    ball = folder / "ball.toml"
    ball.write_text(ball_scene())
    v = math.sqrt(2 * G * 2.0)
    return [
        {"name": "ball launched up", "scene": ball, "params": ["emitters.0.speed=1:20"], "goals": ["peak_height=2m"],
         "tol": 0.02, "trials": 60, "every": 10,
         "axes": [("speed", 1.0, 20.0, v * 0.02 / 2)]},
        {"name": "fountain jet", "scene": fountain_scene(), "params": ["emitters.0.rate=500:4000", "emitters.0.speed=2:8"],
         "goals": ["mean_alive=2000", "peak_height=1.5m"], "tol": 0.05, "trials": 150, "every": None,
         "axes": None},  # filled from the answer found (rate*, v*)
    ]


def grid_runs(axes) -> int:
    """Points of the coarsest grid sure to hold one within δ of the answer on every axis."""
    return math.prod(math.ceil((hi - lo) / (2 * delta)) + 1 for _, lo, hi, delta in axes)


def first_meeting(study, goals, tol: float) -> int | None:
    """1 + the number of the first trial whose every goal error is ≤ tol (None: none did)."""
    from ..tune.goals import errors, parse_goals

    parsed = parse_goals(goals)
    for trial in study.trials:
        found = trial.user_attrs.get("metrics") or {}
        if trial.state.name == "COMPLETE" and all(e <= tol for e in errors(parsed, found)):
            return trial.number + 1
    return None


def measure(seeds: int, out: Path) -> list[dict]:
    from ..tune import tune

    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for problem in problems(Path(folder)):
            counts, answer = [], None
            for seed in range(seeds):
                study = tune(problem["scene"], problem["params"], problem["goals"], problem["trials"],
                             Path(folder) / f"{len(rows)}-{seed}", seed=seed, sheet=0, every=problem["every"])
                counts.append(first_meeting(study, problem["goals"], problem["tol"]))
                answer = answer or (study.best_trial.params if counts[-1] else None)
            axes = problem["axes"]
            if axes is None and answer is not None:
                rate, speed = answer["emitters.0.rate"], answer["emitters.0.speed"]
                axes = [("rate", 500.0, 4000.0, rate * problem["tol"]), ("speed", 2.0, 8.0, speed * problem["tol"] / 2)]
            met = [c for c in counts if c is not None]
            rows.append({"problem": problem["name"], "params": ", ".join(problem["params"]),
                         "goals": ", ".join(problem["goals"]), "tol": problem["tol"], "trials": problem["trials"],
                         "counts": counts, "median": statistics.median(met) if met else None,
                         "worst": max(met) if met else None, "grid": grid_runs(axes) if axes else None})
    return rows


def table(rows: list[dict], seeds: int) -> str:
    lines = ["# bench tune: trials until Optuna's TPE meets the goals, against a grid of the same resolution", "",
             f"{machine_line()}, git {git_revision()}; {seeds} sampler seeds each (0 … {seeds - 1})", "",
             "| problem | tuned | goals (tolerance) | grid runs | TPE trials to meet (median, worst) | per seed | grid / TPE median |",
             "|---|---|---|---:|---:|---|---:|"]
    for r in rows:
        ratio = r["grid"] / r["median"] if r["grid"] and r["median"] else float("nan")
        seeds_text = ", ".join("—" if c is None else str(c) for c in r["counts"])
        lines.append(f"| {r['problem']} | `{r['params']}` | `{r['goals']}` (each within {r['tol']:.0%}) | "
                     f"{r['grid'] or '—':,} | {r['median'] or '—'}, {r['worst'] or '—'} | {seeds_text} (of {r['trials']}) | "
                     f"{ratio:.1f}× ({'met' if ratio >= GOAL else 'missed'}) |")
    lines += ["", "A dash: that seed did not meet the goals within its trials. The grid is counted, not run: "
                  "the coarsest grid whose nearest point to the answer is within the tolerance on every axis "
                  f"(tools/bench/tune.py). Goal: ≥ {GOAL:.0f}× fewer runs than the grid."]
    return "\n".join(lines) + "\n"


def main(args) -> int:
    seeds = 2 if getattr(args, "quick", False) else 5
    rows = measure(seeds, Path(args.out))
    write_result(args.out, "tune.md", table(rows, seeds))
    return 0
