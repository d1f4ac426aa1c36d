"""`taichi-particles bench implicit`: implicit Euler at the frame step against symplectic Euler
at the substeps it needs, on a stiff cloth, at their sag errors.

The workload is `bench cloth`'s (NVIDIA Warp's cloth benchmark, the grid built through
`meshes.add_cloth`: dim × dim particles, spacing 0.1 m, the two top corners pinned,
stretch, shear and bend springs, damping 10 N·s/m, g = −9.81 m/s², float32) made stiff:
k = 1e5 N/m, at Warp's particle mass 0.1 kg and at 0.01 kg (the implicit tests' cloth).
It starts at rest length, hanging, and settles on its static sag: the drop of the lowest
point [m].

- symplectic Euler: dt = 1/60 s in `substeps_for(dt, stable_dt_for(sim))` substeps, the
  fewest that keep it stable (linear theory, 10 % margin);
- implicit Euler (Baraff & Witkin 1998) with each CG preconditioner (Jacobi; symmetric
  Gauss–Seidel by Eisenstat's trick; a smoothed-aggregation multigrid V-cycle): h = 1/60 s, one step per frame, at cg_tolerance 1e-6
  (the default), 1e-3 and 1e-2; and at longer steps, h = 1/30 s and 1/15 s (one step per 2
  and 4 frames: it is stable at any step), at cg_tolerance 1e-2; cg_max_iterations 1000 (so
  every solve reaches its tolerance).

Each method simulates DURATION s from rest; after a warm-up step (JIT excluded) the runs
of one cloth alternate between the methods, ROUNDS rounds; the time is the median over
rounds, the ratio the median of each round's explicit / implicit ratio (the machine is
shared: its speed drifts). Sag error: |sag − sag_ref| at the end of the run, against the
static equilibrium of the same springs and weights found by Newton's method in numpy
(bench/equilibrium.py, float64), which is what both methods settle on; CG iterations per
step: mean and most over the run. "At equal sag error": per cloth, the fastest implicit row
whose sag error is at most symplectic Euler's.
"""
import statistics
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

from ... import runtime
from . import git_revision, machine_line, write_csv, write_result

SPACING, KS, DAMPING, G, FPS = 0.1, 1e5, 10.0, -9.81, 60
"""the workload: [m], [N/m], [N·s/m], [m/s²], frames per second (dt = 1/FPS s)"""
MASSES = (0.1, 0.01)
"""particle masses [kg]: Warp's, and the implicit tests' cloth"""
DIMS = (16, 32, 64)
TOLERANCES = (1e-6, 1e-3, 1e-2)
"""implicit Euler's cg_tolerance values at one step per frame (1e-6 is the default)"""
PRECONDITIONERS = ("jacobi", "gauss_seidel", "multigrid")
LONG_STEPS, LONG_TOLERANCE = (2, 4), 1e-2
"""implicit Euler's longer steps (frames per step: h = 1/30 s, 1/15 s) and their cg_tolerance"""
MAX_ITERATIONS = 1000
DURATION, ROUNDS = 2.0, 3
"""simulated seconds per run; timed rounds"""
QUICK = dict(dims=(16,), masses=(0.01,), tolerances=(1e-2,), long_steps=(4,), duration=1.0, rounds=1)


def cloth_scene(dim: int, mass: float, integrator: str, substeps: int = 1, tolerance: float = 1e-6,
                frames_per_step: int = 1, preconditioner: str = "auto"):
    """The stiff benchmark cloth as a Scene (dt = frames_per_step / FPS s), and the grid dict of
    meshes.add_cloth."""
    from ...scene import Scene
    from ...scene.builders import add_cloth

    scene = Scene.create(dt=frames_per_step / FPS, steps=FPS, integrator=integrator, substeps=substeps,
                         cg_tolerance=tolerance, cg_max_iterations=MAX_ITERATIONS, cg_preconditioner=preconditioner)
    cloth = add_cloth(scene, nx=dim, ny=dim, spacing=SPACING, ks=KS, kd=DAMPING, mass=mass, pinned="top_corners")
    scene.add_force("gravity", g=[0.0, G, 0.0])
    return scene, cloth


def sag(x: np.ndarray, x0: np.ndarray) -> float:
    """Drop of the lowest point [m]: the lowest height at the start minus the lowest height at x."""
    return float(np.min(x0[:, 1]) - np.min(np.asarray(x, np.float64)[:, 1]))


def reference_sag(cloth: dict) -> tuple[float, float]:
    """(sag [m], largest residual force [N]) of the static equilibrium (planar: the cloth hangs in z = 0)."""
    from .equilibrium import static_equilibrium

    ref = static_equilibrium(cloth["positions"][:, :2], cloth["mass"], cloth["pinned"], cloth["pairs"], cloth["ks"],
                             cloth["rest"], [0.0, G])
    return sag(np.c_[ref["x"], np.zeros(len(ref["x"]))], cloth["positions"]), ref["residual"]


class Method:
    """One method on one cloth: a frozen Simulation, warmed; `run()` times `steps` steps from rest."""

    def __init__(self, label: str, scene, steps: int, tolerance: float | None = None):
        from ...engine.simulation import Simulation

        self.label, self.steps, self.tolerance = label, steps, tolerance
        self.sim = Simulation(scene, tunable=False)
        self.substeps, self.h = self.sim.system.substeps, scene.simulation.dt
        self.preconditioner = self.sim.integrator.preconditioner if self.sim.integrator.iterative else None
        self.sim.step(1)  # JIT (and multigrid's hierarchy, with its own JIT)
        self.setup_s = None
        """[s] multigrid's one-time hierarchy build, warm (its first includes JIT), not in the times"""
        if self.preconditioner == "multigrid" and self.sim.integrator.multigrid:
            self.sim.reset()  # built again from the initial state, as the first time: the same hierarchy
            self.setup_s = self.sim.integrator.build_multigrid(self.sim.system, self.sim.system.dt / self.substeps)
        self.times: list[float] = []

    def run(self) -> None:
        from ...errors import SimulationBlowUp

        sim = self.sim
        sim.reset()
        if sim.integrator.iterative:
            sim.integrator.reset_counts()
        t0 = time.perf_counter()
        self.blew_up_at = None
        try:
            sim.step(self.steps)
        except SimulationBlowUp as err:
            self.blew_up_at = err.step
        self.times.append(time.perf_counter() - t0)
        self.x = sim.positions()

    def cg(self) -> tuple[float, int] | None:
        solver = self.sim.integrator
        if not solver.iterative:
            return None
        return solver.iterations / max(solver.solves, 1), solver.most_iterations


def bench_cloth(dim: int, mass: float, config: dict) -> list[dict]:
    """Rows for one cloth: every method's time, ratio, CG iterations and sag error."""
    from ...engine.simulation import Simulation
    from ...engine.stability import check, stable_dt_for, substeps_for

    frames = int(round(config["duration"] * FPS))
    probe = Simulation(cloth_scene(dim, mass, "symplectic_euler")[0], tunable=False)
    limit = stable_dt_for(probe)
    facts = check(probe)
    substeps = substeps_for(1.0 / FPS, limit)
    probe.close()
    scene, cloth = cloth_scene(dim, mass, "symplectic_euler", substeps=substeps)
    methods = [Method("symplectic_euler", scene, frames)]
    runs = [(1, tol) for tol in config["tolerances"]] + [(k, LONG_TOLERANCE) for k in config["long_steps"]]
    for k, tol in runs:
        for pc in PRECONDITIONERS:
            implicit = cloth_scene(dim, mass, "implicit_euler", tolerance=tol, frames_per_step=k, preconditioner=pc)[0]
            methods.append(Method(f"implicit_euler, {pc}, h = {Fraction(k, FPS)} s, cg_tolerance {tol:g}", implicit,
                                  frames // k, tol))
    ratios = {m.label: [] for m in methods[1:]}
    for _ in range(config["rounds"]):
        for m in methods:
            m.run()
        for m in methods[1:]:
            ratios[m.label].append(methods[0].times[-1] / m.times[-1])
    sag_ref, residual = reference_sag(cloth)
    rows = []
    for m in methods:
        s = sag(m.x, cloth["positions"])
        cg = m.cg()
        ms = 1e3 * statistics.median(m.times) / config["duration"]
        rows.append(dict(dim=dim, mass=mass, particles=dim * dim, springs=len(cloth["pairs"]), method=m.label,
                         preconditioner=m.preconditioner, cg_tolerance=m.tolerance, h=m.h,
                         frames_per_step=round(m.h * FPS), substeps=m.substeps,
                         h_omega=facts["mode"]["omega"] * m.h / m.substeps,
                         stable_dt=limit, ms_per_sim_s=ms,
                         speedup=statistics.median(ratios[m.label]) if m.label in ratios else 1.0,
                         cg_mean=cg[0] if cg else None, cg_max=cg[1] if cg else None,
                         sag=s, sag_ref=sag_ref, sag_error=abs(s - sag_ref), sag_rel_error=abs(s - sag_ref) / sag_ref,
                         ref_residual=residual, blew_up_at=m.blew_up_at, setup_s=m.setup_s,
                         finite=m.blew_up_at is None and bool(np.isfinite(m.x).all()),
                         rounds=config["rounds"], duration=config["duration"]))
        m.sim.close()
    return rows


def step_text(row: dict) -> str:
    """The step as a fraction of a second: "1/60", "1/30"."""
    return str(Fraction(row["frames_per_step"], FPS))


def equal_error(rows: list[dict]) -> list[dict]:
    """Per cloth: symplectic Euler's row and the fastest implicit row whose sag error is at most
    its own (None where none is), and the fastest implicit row at one step per frame."""
    out = []
    for key in dict.fromkeys((r["dim"], r["mass"]) for r in rows):
        cloth = [r for r in rows if (r["dim"], r["mass"]) == key]
        explicit = next(r for r in cloth if r["method"] == "symplectic_euler")
        implicit = [r for r in cloth if r["method"] != "symplectic_euler" and r["finite"]]
        fair = [r for r in implicit if r["sag_error"] <= explicit["sag_error"]]
        per_frame = [r for r in implicit if r["frames_per_step"] == 1]
        out.append(dict(explicit=explicit, best=max(fair, key=lambda r: r["speedup"], default=None),
                        per_frame=max(per_frame, key=lambda r: r["speedup"], default=None)))
    return out


def markdown(rows: list[dict], config: dict, machine: str, seconds: float) -> str:
    lines = ["# Implicit Euler against symplectic Euler at its stable substeps\n",
             f"Machine: {machine}; git {git_revision()}; run took {seconds:.0f} s.\n",
             f"The benchmark cloth (`bench cloth`'s workload: spacing {SPACING} m, top corners pinned, stretch, shear "
             f"and bend springs, damping {DAMPING:g} N·s/m, float32) at k = {KS:g} N/m, hanging from rest at rest "
             f"length for {config['duration']:g} s. Symplectic Euler: dt = 1/{FPS} s in the fewest substeps "
             f"`stable_dt_for` allows; implicit Euler: each CG preconditioner (Jacobi; symmetric Gauss–Seidel by "
             f"Eisenstat's trick; multigrid: a smoothed-aggregation V-cycle), one step per frame (h = 1/{FPS} s) at each cg_tolerance, and one step per "
             f"{', '.join(str(k) for k in config['long_steps'])} frames at cg_tolerance {LONG_TOLERANCE:g} "
             f"(at most {MAX_ITERATIONS} iterations). Time: ms of wall clock per simulated second, median of "
             f"{config['rounds']} alternating rounds, JIT excluded; speed-up: median of the rounds' explicit / implicit "
             "time ratios. Sag: drop of the lowest point [m] at the end of the run; its error is against the static "
             "equilibrium by Newton's method in numpy (float64), which both methods settle on. The machine is shared "
             "with other work: single timings are noisy, the ratios less so.\n",
             "| dim | m [kg] | method | preconditioner | h [s] | substeps (h·ω_max per substep) | ms / simulated s "
             "| speed-up | cg_tolerance | CG iterations / step, mean / most | sag [m] | sag error [m] (relative) |",
             "|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        explicit = r["method"] == "symplectic_euler"
        cg = "—" if r["cg_mean"] is None else f"{r['cg_mean']:.1f} / {r['cg_max']}"
        speed = "1 (baseline)" if explicit else f"{r['speedup']:.2f}×"
        sag_text = f"{r['sag']:.6g}" if r["finite"] else f"blew up at step {r['blew_up_at']}"
        lines.append(f"| {r['dim']} | {r['mass']:g} | {'symplectic_euler' if explicit else 'implicit_euler'} "
                     f"| {r['preconditioner'] or '—'} | {step_text(r)} | {r['substeps']} ({r['h_omega']:.3g}) "
                     f"| {r['ms_per_sim_s']:.4g} | {speed} | {'—' if explicit else format(r['cg_tolerance'], 'g')} "
                     f"| {cg} | {sag_text} | {r['sag_error']:.2g} ({r['sag_rel_error']:.2g}) |")
    lines += ["\nAt equal sag error: per cloth, the fastest implicit row whose sag error is at most symplectic "
              "Euler's, and the fastest at one step per frame (whatever its error):\n",
              "| dim | m [kg] | symplectic Euler's relative sag error | fastest at equal error: h [s], preconditioner, "
              "cg_tolerance, speed-up, relative sag error | fastest at one step per frame: preconditioner, "
              "cg_tolerance, speed-up, relative sag error |", "|---:|---:|---:|---|---|"]
    for e in equal_error(rows):
        x, best, frame = e["explicit"], e["best"], e["per_frame"]
        fair = "none" if best is None else (f"{step_text(best)}, {best['preconditioner']}, {best['cg_tolerance']:g}, "
                                            f"**{best['speedup']:.2f}×**, {best['sag_rel_error']:.2g}")
        one = "none" if frame is None else (f"{frame['preconditioner']}, {frame['cg_tolerance']:g}, "
                                            f"**{frame['speedup']:.2f}×**, {frame['sag_rel_error']:.2g}")
        lines.append(f"| {x['dim']} | {x['mass']:g} | {x['sag_rel_error']:.2g} | {fair} | {one} |")
    setups = {}
    for r in rows:
        if r.get("setup_s") is not None:
            setups.setdefault((r["dim"], r["mass"]), []).append(r["setup_s"])
    if setups:
        lines += ["\nMultigrid's hierarchy, built once at the first step from its matrix (a kernel for the blocks, "
                  "then numpy), not in the times above; timed warm (the first build also compiles), median over "
                  "its rows: " + ", ".join(
                      f"{d} × {d}, m = {m:g}: {1e3 * statistics.median(v):.0f} ms" for (d, m), v in setups.items()) + "."]
    refs = {(r["dim"], r["mass"]): (r["sag_ref"], r["ref_residual"]) for r in rows}
    lines += ["\nStatic sag by Newton's method (float64; largest residual force on a free particle):\n",
              "| dim | m [kg] | sag [m] | residual [N] |", "|---:|---:|---:|---:|"]
    lines += [f"| {d} | {m:g} | {s:.6g} | {res:.1g} |" for (d, m), (s, res) in refs.items()]
    return "\n".join(lines) + "\n"


def bench_implicit(out_dir, quick: bool = False, dims=None) -> dict:
    """Run the benchmark; write implicit.md and implicit.csv into out_dir.

    quick=True: one 16 × 16 cloth at m = 0.01 kg, cg_tolerance 1e-2 at one step per frame and per
    4 frames, every preconditioner, 1 s, one round.
    Returns {"rows", "markdown", "files"}."""
    runtime.init("cpu")
    config = dict(dims=DIMS, masses=MASSES, tolerances=TOLERANCES, long_steps=LONG_STEPS, duration=DURATION,
                  rounds=ROUNDS)
    if quick:
        config.update(QUICK)
    if dims:
        config["dims"] = tuple(dims)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    rows = []
    for dim in config["dims"]:
        for mass in config["masses"]:
            rows += bench_cloth(dim, mass, config)
    text = markdown(rows, config, machine_line(), time.perf_counter() - start)
    files = [out / "implicit.md", out / "implicit.csv"]
    write_result(out, files[0].name, text)  # printed first: a failed write loses no result
    write_csv(files[1], rows)
    return {"rows": rows, "markdown": text, "files": files}


def main(args) -> int:
    """CLI entry: `taichi-particles bench implicit [--out DIR] [--quick] [--dims 16,32]`."""
    dims = getattr(args, "dims", None)
    dims = [int(d) for d in dims.split(",")] if isinstance(dims, str) else dims
    bench_implicit(args.out, quick=getattr(args, "quick", False), dims=dims)  # prints its Markdown
    return 0
