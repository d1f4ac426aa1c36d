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
- implicit Euler (Baraff & Witkin 1998): dt = 1/60 s, one step per frame, at cg_tolerance
  1e-6 (the default), 1e-3 and 1e-2, cg_max_iterations 1000 (so every solve reaches its
  tolerance).

Each method simulates DURATION s from rest; after a warm-up step (JIT excluded) the runs
of one cloth alternate between the methods, ROUNDS rounds; the time is the median over
rounds, the ratio the median of each round's explicit / implicit ratio (the machine is
shared: its speed drifts). Sag error: |sag − sag_ref| at the end of the run, against the
static equilibrium of the same springs and weights found by Newton's method in numpy
(bench/equilibrium.py, float64), which is what both methods settle on; CG iterations per
step: mean and most over the run.
"""
import statistics
import time
from pathlib import Path

import numpy as np

from .. import runtime
from . import git_revision, machine_line, write_csv

SPACING, KS, DAMPING, G, FPS = 0.1, 1e5, 10.0, -9.81, 60
"""the workload: [m], [N/m], [N·s/m], [m/s²], frames per second (dt = 1/FPS s)"""
MASSES = (0.1, 0.01)
"""particle masses [kg]: Warp's, and the implicit tests' cloth"""
DIMS = (16, 32, 64)
TOLERANCES = (1e-6, 1e-3, 1e-2)
"""implicit Euler's cg_tolerance values (1e-6 is the default)"""
MAX_ITERATIONS = 1000
DURATION, ROUNDS = 2.0, 3
"""simulated seconds per run; timed rounds"""
QUICK = dict(dims=(16,), masses=(0.01,), tolerances=(1e-6, 1e-2), duration=1.0, rounds=1)


def cloth_scene(dim: int, mass: float, integrator: str, substeps: int = 1, tolerance: float = 1e-6):
    """The stiff benchmark cloth as a Scene, and the grid dict of meshes.add_cloth."""
    from ..meshes import add_cloth
    from ..scene import Scene

    scene = Scene.create(dt=1.0 / FPS, steps=FPS, integrator=integrator, substeps=substeps,
                         cg_tolerance=tolerance, cg_max_iterations=MAX_ITERATIONS)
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
    """One method on one cloth: a frozen Simulation, warmed; `run()` times DURATION s from rest."""

    def __init__(self, label: str, scene, frames: int):
        from ..simulation import Simulation

        self.label, self.frames = label, frames
        self.sim = Simulation(scene, tunable=False)
        self.substeps = self.sim.model.substeps
        self.sim.step(1)  # JIT
        self.times: list[float] = []

    def run(self) -> None:
        from ..errors import SimulationBlowUp

        sim = self.sim
        sim.reset()
        if hasattr(sim.integrator, "reset_counts"):
            sim.integrator.reset_counts()
        t0 = time.perf_counter()
        self.blew_up_at = None
        try:
            sim.step(self.frames)
        except SimulationBlowUp as err:
            self.blew_up_at = err.step
        self.times.append(time.perf_counter() - t0)
        self.x = sim.positions()

    def cg(self) -> tuple[float, int] | None:
        solver = self.sim.integrator
        if not hasattr(solver, "reset_counts"):
            return None
        return solver.iterations / max(solver.solves, 1), solver.most_iterations


def bench_cloth(dim: int, mass: float, config: dict) -> list[dict]:
    """Rows for one cloth: every method's time, ratio, CG iterations and sag error."""
    from ..simulation import Simulation
    from ..stability import check, stable_dt_for, substeps_for

    frames = int(round(config["duration"] * FPS))
    probe = Simulation(cloth_scene(dim, mass, "symplectic_euler")[0], tunable=False)
    limit = stable_dt_for(probe)
    facts = check(probe)
    substeps = substeps_for(1.0 / FPS, limit)
    probe.close()
    scene, cloth = cloth_scene(dim, mass, "symplectic_euler", substeps=substeps)
    methods = [Method("symplectic_euler", scene, frames)]
    for tol in config["tolerances"]:
        methods.append(Method(f"implicit_euler, cg_tolerance {tol:g}", cloth_scene(dim, mass, "implicit_euler",
                                                                                    tolerance=tol)[0], frames))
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
                         substeps=m.substeps, h_omega=facts["mode"]["omega"] / FPS / m.substeps,
                         stable_dt=limit, ms_per_sim_s=ms,
                         speedup=statistics.median(ratios[m.label]) if m.label in ratios else 1.0,
                         cg_mean=cg[0] if cg else None, cg_max=cg[1] if cg else None,
                         sag=s, sag_ref=sag_ref, sag_error=abs(s - sag_ref), sag_rel_error=abs(s - sag_ref) / sag_ref,
                         ref_residual=residual, blew_up_at=m.blew_up_at,
                         finite=m.blew_up_at is None and bool(np.isfinite(m.x).all()),
                         rounds=config["rounds"], duration=config["duration"]))
        m.sim.close()
    return rows


def markdown(rows: list[dict], config: dict, machine: str, seconds: float) -> str:
    lines = ["# Implicit Euler at the frame step against symplectic Euler at its stable substeps\n",
             f"Machine: {machine}; git {git_revision()}; run took {seconds:.0f} s.\n",
             f"The benchmark cloth (`bench cloth`'s workload: spacing {SPACING} m, top corners pinned, stretch, shear "
             f"and bend springs, damping {DAMPING:g} N·s/m, float32) at k = {KS:g} N/m, hanging from rest at rest "
             f"length for {config['duration']:g} s. Symplectic Euler: dt = 1/{FPS} s in the fewest substeps "
             f"`stable_dt_for` allows; implicit Euler: dt = 1/{FPS} s, one step per frame, CG to cg_tolerance "
             f"(at most {MAX_ITERATIONS} iterations). Time: ms of wall clock per simulated second, median of "
             f"{config['rounds']} alternating rounds, JIT excluded; speed-up: median of the rounds' explicit / implicit "
             "time ratios. Sag: drop of the lowest point [m] at the end of the run; its error is against the static "
             "equilibrium by Newton's method in numpy (float64), which both methods settle on. The machine is shared "
             "with other work: single timings are noisy, the ratios less so.\n",
             "| dim | m [kg] | method | substeps (h·ω_max) | ms / simulated s | speed-up | CG iterations / step, mean / most "
             "| sag [m] | sag error [m] (relative) |",
             "|---:|---:|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        cg = "—" if r["cg_mean"] is None else f"{r['cg_mean']:.1f} / {r['cg_max']}"
        speed = "1 (baseline)" if r["method"] == "symplectic_euler" else f"{r['speedup']:.2f}×"
        sag_text = f"{r['sag']:.6g}" if r["finite"] else f"blew up at step {r['blew_up_at']}"
        lines.append(f"| {r['dim']} | {r['mass']:g} | {r['method']} | {r['substeps']} ({r['h_omega']:.3g}) "
                     f"| {r['ms_per_sim_s']:.4g} | {speed} | {cg} | {sag_text} "
                     f"| {r['sag_error']:.2g} ({r['sag_rel_error']:.2g}) |")
    refs = {(r["dim"], r["mass"]): (r["sag_ref"], r["ref_residual"]) for r in rows}
    lines += ["\nStatic sag by Newton's method (float64; largest residual force on a free particle):\n",
              "| dim | m [kg] | sag [m] | residual [N] |", "|---:|---:|---:|---:|"]
    lines += [f"| {d} | {m:g} | {s:.6g} | {res:.1g} |" for (d, m), (s, res) in refs.items()]
    return "\n".join(lines) + "\n"


def bench_implicit(out_dir, quick: bool = False, dims=None) -> dict:
    """Run the benchmark; write implicit.md and implicit.csv into out_dir.

    quick=True: one 16 × 16 cloth at m = 0.01 kg, two tolerances, 1 s, one round.
    Returns {"rows", "markdown", "files"}."""
    runtime.init("cpu")
    config = dict(dims=DIMS, masses=MASSES, tolerances=TOLERANCES, duration=DURATION, rounds=ROUNDS)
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
    files[0].write_text(text)
    write_csv(files[1], rows)
    return {"rows": rows, "markdown": text, "files": files}


def main(args) -> int:
    """CLI entry: `taichi-particles bench implicit [--out DIR] [--quick] [--dims 16,32]`."""
    dims = getattr(args, "dims", None)
    dims = [int(d) for d in dims.split(",")] if isinstance(dims, str) else dims
    result = bench_implicit(args.out, quick=getattr(args, "quick", False), dims=dims)
    print(result["markdown"])
    return 0
