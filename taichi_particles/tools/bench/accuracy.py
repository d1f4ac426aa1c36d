"""Work–precision benchmark: every integrator on the reference problems of `problems.py`.

For each problem, integrator, precision (float64, float32) and step dt = T·2^-k
(k = 4…12): the maximum over the whole trajectory, and the final value, of the error
norm e(t) (problems.phase_errors: ‖(Δx, Δv/ω)‖₂ [m] against the closed form, ‖Δx‖₂ for
the bouncing ball), the force evaluations (integrator stages × steps), and the wall time
(median of warm runs of `Simulation.step`, JIT excluded, nothing recorded). Energy error
(relative, max over the run) over 10 and 100 periods for the conservative problems.

Writes accuracy.csv, energy.csv, work_precision_<problem>.png and accuracy.md to out_dir.
"""
import math
import statistics
import time
from pathlib import Path

import numpy as np

from ... import runtime
from ...engine.integrators import INTEGRATORS
from ...engine.simulation import Simulation
from . import git_revision, machine_line, write_csv, write_result
from .problems import PROBLEMS, convergence_order, phase_errors, scale, solve

PREFERRED = ["explicit_euler", "symplectic_euler", "midpoint", "verlet", "rk4", "implicit_euler"]
FULL = dict(problems=list(PROBLEMS), ks=list(range(4, 13)), precisions=["f64", "f32"], repeats=5, energy_k=8)
NOTES = {
    "kepler": "Over 10 periods symplectic Euler's bounded O(h) error is outweighed by its secular O(h²) phase "
              "error at these steps (slope ≈ 2; over one period it measures 0.98, see tests/test_accuracy.py); "
              "midpoint and RK4 are not yet asymptotic at T/2^12 (over one period: 1.98 and 4.16); explicit "
              "Euler never gets below 0.3·scale.",
    "ball": "Event-limited: an impact is resolved to within one step, so every method's error is O(dt) with a "
            "constant that depends on where each impact falls inside a step; the fitted slopes are not orders. "
            "The second-order methods are exact in free flight (constant gravity) and agree to rounding.",
}
"""what the tables of a problem need said beside them"""
QUICK = dict(problems=["oscillator", "kepler"], ks=list(range(5, 11)), precisions=["f64", "f32"], repeats=3, energy_k=6)


def integrator_names() -> list[str]:
    """The engine's integrators, in a fixed order (new ones join at the end)."""
    return [n for n in PREFERRED if n in INTEGRATORS] + sorted(n for n in INTEGRATORS if n not in PREFERRED)


def sweep(sim, problem, integrator: str, precision: str, ks, repeats: int) -> list[dict]:
    """One row per k: dt [s], steps, force_evals, max_error and final_error [m], wall_s [s]."""
    stages = INTEGRATORS[integrator].stages
    rows = []
    for k in ks:
        dt = problem.period * 2.0**-k
        t, x, v, blew = solve(sim, problem, dt)
        err = phase_errors(problem, t, x, v)
        steps = problem.steps(dt)
        row = dict(problem=problem.name, integrator=integrator, precision=precision, k=k, dt=dt, steps=steps,
                   force_evals=stages * steps, max_error=math.inf if blew else float(err.max()),
                   final_error=math.inf if blew else float(err[-1]), blew_up=blew, wall_s=math.nan)
        if not blew:
            times = []
            for _ in range(repeats):
                sim.reset()
                sim.set_dt(dt)
                t0 = time.perf_counter()
                sim.step(steps)
                times.append(time.perf_counter() - t0)
            row["wall_s"] = statistics.median(times)
        rows.append(row)
    return rows


def energy_drift(sim, problem, integrator: str, k: int, periods=(10, 100)) -> dict:
    """Max relative energy error |E − E0|/|E0| over the first `periods` periods at dt = T·2^-k."""
    dt = problem.period * 2.0**-k
    t, x, v, blew = solve(sim, problem, dt, duration=max(periods) * problem.period)
    energy = problem.energy(np.asarray(x[:, problem.particle], np.float64), np.asarray(v[:, problem.particle], np.float64))
    rel = np.abs(energy - energy[0]) / abs(energy[0])
    row = dict(problem=problem.name, integrator=integrator, k=k, dt=dt, blew_up=blew)
    for p in periods:
        n = problem.steps(dt, p * problem.period) + 1
        row[f"energy_{p}"] = float(rel[:n].max()) if not blew or len(rel) >= n else math.inf
    return row


def summarise(rows: list[dict], problem) -> list[dict]:
    """Per integrator: measured orders (float64, max and final error), the fitted dts, and
    where float32 stops improving (its smallest max error and the dt there)."""
    out, s = [], scale(problem)
    for name in dict.fromkeys(r["integrator"] for r in rows):
        mine = {p: [r for r in rows if r["integrator"] == name and r["precision"] == p] for p in ("f64", "f32")}
        item = dict(problem=problem.name, integrator=name, formal=INTEGRATORS[name].order)
        f64 = mine["f64"]
        if f64:
            dts = [r["dt"] for r in f64]
            item["order_max"], item["fit_dts"] = convergence_order(dts, [r["max_error"] for r in f64], "f64", s)
            item["order_final"], _ = convergence_order(dts, [r["final_error"] for r in f64], "f64", s)
        if mine["f32"]:
            best = min(mine["f32"], key=lambda r: (r["max_error"], -r["k"]))
            same = [r for r in f64 if r["k"] == best["k"]]
            item.update(f32_best_k=best["k"], f32_best=best["max_error"], f64_there=same[0]["max_error"] if same else math.nan,
                        f32_last=best["k"] == max(r["k"] for r in mine["f32"]))
        out.append(item)
    return out


# -- output ---------------------------------------------------------------------------------
def _fmt(value: float, spec: str = ".2e") -> str:
    return "—" if value is None or (isinstance(value, float) and math.isnan(value)) else (
        "blew up" if isinstance(value, float) and math.isinf(value) else format(value, spec))


def _k_range(dts, period) -> str:
    if not dts:
        return "—"
    ks = sorted(round(-math.log2(d / period)) for d in dts)
    return f"T/2^{ks[0]}…T/2^{ks[-1]}"


def plot(rows: list[dict], problem, path: Path, machine: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    colours = dict(zip(integrator_names(), plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for name in dict.fromkeys(r["integrator"] for r in rows):
        for precision, style, marker in (("f64", "-", "o"), ("f32", "--", "^")):
            mine = [r for r in rows if r["integrator"] == name and r["precision"] == precision and math.isfinite(r["max_error"])]
            if not mine:
                continue
            err = [r["max_error"] for r in mine]
            for ax, key in zip(axes, ("wall_s", "force_evals")):
                ax.plot(err, [r[key] for r in mine], style, marker=marker, ms=4, color=colours.get(name),
                        label=f"{name} {precision}")
    norm = "max_t ‖Δx‖₂ [m]" if problem.norm == "position" else "max_t ‖(Δx, Δv/ω)‖₂ [m], ω = 2π/T"
    for ax, label in zip(axes, ("wall time [s] (median of warm runs)", "force evaluations (stages × steps)")):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"error: {norm}")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=7, ncol=2, title="float64 solid, float32 dashed", title_fontsize=7)
    fig.suptitle(f"Work–precision: {problem.title}; reference: closed form; dt = T·2^-k, T = {problem.period:.4g} s\n"
                 f"{machine}", fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown(summary: list[dict], energy: list[dict], rows: list[dict], config: dict, machine: str, seconds: float) -> str:
    lines = [f"# Accuracy: work–precision of the integrators\n",
             f"Machine: {machine}; git {git_revision()}; run took {seconds:.0f} s.\n",
             "Error norm: e = max over every step of the trajectory of ‖(x − x_exact, (v − v_exact)/ω)‖₂ [m], "
             "ω = 2π/T, against the closed form (bouncing ball: ‖x − x_exact‖₂, because v jumps at each impact). "
             f"Steps dt = T·2^-k, k = {config['ks'][0]}…{config['ks'][-1]}; wall time: median of {config['repeats']} warm runs "
             "of Simulation.step (JIT excluded; the whole run is one serial kernel launch, so short runs are dominated by "
             "the ~0.1 ms launch and watchdog read). Figures: work_precision_<problem>.png (float64 solid, float32 dashed).\n",
             "Order: least-squares slope of log e against log dt (float64) over the asymptotic range: candidate points "
             "have 1e4·ε·scale < e < 0.3·scale; the fit starts at the 3 finest and adds coarser points (≤ 5) while each new "
             "local slope is within 0.25 of the fit. float32 column: the smallest float32 error and the step where it is "
             "reached (float32 stops improving there), beside float64 at that step.\n"]
    for name in config["problems"]:
        problem = PROBLEMS[name]
        lines += [f"\n## {problem.title}\n", "| integrator | formal | order (max e) | fitted over | order (final e) "
                  "| f64 max e at T/2^8 | f32 best max e | at dt | f64 there |", "|---|---:|---:|---|---:|---:|---:|---|---:|"]
        for s in (x for x in summary if x["problem"] == name):
            at8 = [r["max_error"] for r in rows if r["problem"] == name and r["integrator"] == s["integrator"]
                   and r["precision"] == "f64" and r["k"] == 8]
            where = "—" if "f32_best_k" not in s else f"T/2^{s['f32_best_k']}" + (" (finest: still improving)" if s["f32_last"] else "")
            lines.append(f"| {s['integrator']} | {s['formal']} | {_fmt(s.get('order_max', math.nan), '.2f')} "
                         f"| {_k_range(s.get('fit_dts', []), problem.period)} | {_fmt(s.get('order_final', math.nan), '.2f')} "
                         f"| {_fmt(at8[0] if at8 else math.nan)} | {_fmt(s.get('f32_best', math.nan))} | {where} "
                         f"| {_fmt(s.get('f64_there', math.nan))} |")
        if name in NOTES:
            lines.append(f"\n{NOTES[name]}")
    if energy:
        lines += ["\n## Energy error (float64, relative, max over the run)\n",
                  "| problem | integrator | dt | over 10 periods | over 100 periods | ratio |", "|---|---|---|---:|---:|---:|"]
        for e in energy:
            ratio = e["energy_100"] / e["energy_10"] if e["energy_10"] > 0 and math.isfinite(e["energy_100"]) else math.nan
            lines.append(f"| {e['problem']} | {e['integrator']} | T/2^{e['k']} | {_fmt(e['energy_10'])} "
                         f"| {_fmt(e['energy_100'])} | {_fmt(ratio, '.2f')} |")
    lines += ["\n## All errors (max e over the trajectory)\n",
              "| problem | integrator | prec | " + " | ".join(f"T/2^{k}" for k in config["ks"]) + " |",
              "|---|---|---|" + "---:|" * len(config["ks"])]
    for name in config["problems"]:
        for integ in integrator_names():
            for precision in config["precisions"]:
                mine = {r["k"]: r["max_error"] for r in rows if (r["problem"], r["integrator"], r["precision"]) == (name, integ, precision)}
                if mine:
                    lines.append(f"| {name} | {integ} | {precision} | " + " | ".join(_fmt(mine.get(k, math.nan)) for k in config["ks"]) + " |")
    return "\n".join(lines) + "\n"


def bench_accuracy(out_dir, quick: bool = False, problems=None, integrators=None) -> dict:
    """Run the work–precision benchmark; write CSV, PNG and Markdown into out_dir.

    quick=True: 2 problems, k = 5…10, 3 timing runs (a smoke run, well under a minute).
    `problems` / `integrators`: only these names (default: all). Returns {"rows", "summary", "energy", "markdown", "files"}."""
    runtime.init("cpu")
    config = dict(QUICK if quick else FULL)
    if problems is not None:
        config["problems"] = list(problems)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    machine, start = machine_line(), time.perf_counter()
    rows, summary, energy, files = [], [], [], []
    for name in config["problems"]:
        problem = PROBLEMS[name]
        mine = []
        for integrator in integrators or integrator_names():
            for precision in config["precisions"]:
                sim = Simulation(problem.scene(integrator, precision, problem.period * 2.0 ** -config["ks"][0]))
                mine += sweep(sim, problem, integrator, precision, config["ks"], config["repeats"])
                if precision == "f64" and problem.energy is not None:
                    energy.append(energy_drift(sim, problem, integrator, config["energy_k"]))
        rows += mine
        summary += summarise(mine, problem)
    text = markdown(summary, energy, rows, config, machine, time.perf_counter() - start)
    write_result(out, "accuracy.md", text)  # printed first: a failed write loses no result
    for name in config["problems"]:
        path = out / f"work_precision_{name}.png"
        plot([r for r in rows if r["problem"] == name], PROBLEMS[name], path, machine)
        files.append(path)
    write_csv(out / "accuracy.csv", rows)
    write_csv(out / "energy.csv", energy)
    files += [out / "accuracy.csv", out / "energy.csv", out / "accuracy.md"]
    return {"rows": rows, "summary": summary, "energy": energy, "markdown": text, "files": files}


def main(args) -> int:
    """CLI entry: `taichi-particles bench accuracy [--out DIR] [--quick]`."""
    bench_accuracy(args.out, quick=getattr(args, "quick", False))  # prints its Markdown
    return 0
