"""Stability benchmark: measured step limits of every integrator beside linear theory.

1. A 1-D spring (ω = 1, damping ratio ζ = 0, 0.1, 1): the largest stable h·ω found by
   bisection, "unstable" meaning the energy ½v² + ½ω²x² exceeds 100× its start within N
   steps (or the watchdog fires), for two N; theory from `stability.theory_limit`.
2. Spring cloths (meshes.cloth_grid: structural, shear and bend springs): a stiffness
   sweep at dt = 1 ms and at the frame step dt = 1/60 s, a mass-ratio sweep at 1 ms, and a
   dt bisection, each beside the prediction of `stability.stable_dt_for` (power-iteration
   ω_max) and the Gershgorin-safe step. A cloth run fails when the watchdog fires
   (non-finite, or |x| > 10 m) within N steps. Implicit Euler's rows give its CG iterations
   per step (mean / most).

Bisections stop at h·ω = 64 (`TOP`): a method stable there (implicit Euler) is reported
as "≥ 64", the largest step tried, not as a measured limit.

Writes stability.md, stability_1d.csv and stability_cloth.csv to out_dir.
"""
import math
import time
from pathlib import Path

import numpy as np

from ... import runtime
from ...engine.integrators import INTEGRATORS
from ...engine.simulation import Simulation
from ...engine.stability import ONE_STEP, check, theory_limit
from ...errors import SimulationBlowUp
from ...scene import Scene
from ...scene.builders import add_cloth
from . import git_revision, machine_line, write_csv, write_result
from .accuracy import PREFERRED, integrator_names

ENERGY_FACTOR = 100.0
FULL = dict(zetas=[0.0, 0.1, 1.0], spring_steps=[1000, 10000], cloth=16, cloth_steps=2000,
            ks=[1e1, 1e2, 1e3, 1e4, 1e5], ratios=[1, 3, 10, 30, 100, 300, 1000])
QUICK = dict(zetas=[0.0, 0.1], spring_steps=[1000], cloth=8, cloth_steps=500, ks=[1e1, 1e3, 1e5], ratios=[1, 100, 1000])
CLOTH = dict(spacing=1 / 15, mass=0.01, kd=0.01, dt=1e-3, frame_dt=1 / 60, ks=100.0, limit=10.0)
"""cloth set-up: spacing [m], mean particle mass [kg], spring damping [N·s/m], fixed dt and
the frame step [s], base stiffness [N/m], watchdog position limit [m]"""
TOP = 64.0
"""bisections search h·ω (1-D spring: h [s] at ω = 1) up to this; stable there is reported as ≥ TOP"""


def bisect(unstable, lo: float, hi: float, rel: float = 1e-3, top: float = TOP) -> float:
    """Largest x in [lo, ∞) with unstable(x) False, assuming one stable → unstable change;
    geometric bisection to relative width `rel`. 0.0 if unstable at lo, inf if stable at `top`."""
    if unstable(lo):
        return 0.0
    while not unstable(hi):
        lo, hi = hi, 2 * hi
        if hi > top:
            return math.inf
    while hi / lo > 1 + rel:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return lo


# -- 1. the 1-D spring ---------------------------------------------------------------------
def spring_scene(integrator: str, zeta: float = 0.0) -> Scene:
    """Unit mass on a zero-rest-length spring (k = 1 N/m, k_d = 2ζ) to a pinned anchor, 1-D along x."""
    scene = Scene.create(dt=0.1, steps=1, integrator=integrator, precision="f64", position_limit=1e12)
    scene.add_particles(position=[[0, 0, 0], [1, 0, 0]], mass=[1.0, 1.0], pinned=[0])
    scene.add_springs(pairs=[[0, 1]], ks=1.0, kd=2 * zeta, rest_length=0.0)
    return scene


def spring_unstable(sim, h: float, steps: int) -> bool:
    """Energy above ENERGY_FACTOR × its start within `steps` steps of h [s] (ω = 1)?"""
    sim.reset()
    sim.set_dt(h)
    try:
        traj = sim.run(steps=steps, every=1)
    except SimulationBlowUp:
        return True
    x, v = traj.x[:, 1], traj.v[:, 1]
    energy = 0.5 * (v**2).sum(1) + 0.5 * (x**2).sum(1)
    return bool(energy.max() > ENERGY_FACTOR * energy[0])


def spring_limits(zetas, steps_list, names=None) -> list[dict]:
    """Rows: integrator, zeta, theory (h·ω), measured_<N> (h·ω) for each N; theory-only rows for
    integrators with a linear model but no engine implementation. `names`: only these integrators."""
    rows = []
    for name in names or integrator_names() + [n for n in PREFERRED if n in ONE_STEP and n not in INTEGRATORS]:
        sim = Simulation(spring_scene(name)) if name in INTEGRATORS else None
        for zeta in zetas:
            row = dict(integrator=name, zeta=zeta, theory=theory_limit(name, zeta) if name in ONE_STEP else math.nan)
            for n in steps_list:
                if sim is None:
                    row[f"measured_{n}"] = None
                    continue
                sim.springs.kd.from_numpy(np.array([2 * zeta]))  # k_d is a field: no recompile
                row[f"measured_{n}"] = bisect(lambda h: spring_unstable(sim, h, n), 1e-3, 4.0)
            rows.append(row)
    return rows


# -- 2. cloths -----------------------------------------------------------------------------
def cloth_scene(integrator: str, n: int, ks: float = CLOTH["ks"], ratio: float = 1.0, hanging: bool = True,
                kd: float = CLOTH["kd"], dt: float = CLOTH["dt"]) -> Scene:
    """An n × n cloth 1 m wide. hanging: top row pinned, under gravity, from rest; else two top
    corners pinned, no gravity, in-plane random velocities of 1 mm/s (the linear regime).
    ratio: heavy/light mass on a checkerboard with the mean mass CLOTH["mass"] kept."""
    scene = Scene.create(dt=dt, steps=1, integrator=integrator, precision="f64", position_limit=CLOTH["limit"])
    light = 2 * CLOTH["mass"] / (1 + ratio)
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    mass = np.where((i + j).ravel() % 2 == 0, light, ratio * light)
    velocity = (0.0, 0.0, 0.0)
    if not hanging:
        velocity = np.random.default_rng(0).normal(size=(n * n, 3)) * 1e-3
        velocity[:, 2] = 0.0
    spacing = 1.0 / (n - 1)
    add_cloth(scene, velocity=velocity, nx=n, ny=n, spacing=spacing, ks=ks, kd=kd, mass=mass,
              pinned="top_edge" if hanging else "top_corners", origin=(-0.5, 0.5, 0.0))
    if hanging:
        scene.add_force("gravity", g=[0.0, -9.81, 0.0])
    return scene


def cloth_fails(sim, dt: float, steps: int):
    """Step at which the watchdog fired within `steps` steps of dt [s], or None."""
    sim.reset()
    sim.set_dt(dt)
    try:
        sim.step(steps)
    except SimulationBlowUp as err:
        return err.step
    return None


def cloth_run(sim, dt: float, steps: int) -> dict:
    """failed_at (cloth_fails) and, for an iterative solver, cg_mean / cg_max: its CG
    iterations per step over the run."""
    solver = sim.integrator
    if solver.iterative:
        solver.reset_counts()
    out = dict(dt=dt, failed_at=cloth_fails(sim, dt, steps))
    if solver.iterative and solver.solves:
        out.update(cg_mean=solver.iterations / solver.solves, cg_max=solver.most_iterations)
    return out


def _predicted(sim) -> dict:
    c = check(sim)
    return dict(omega_power=c["mode"]["omega"], omega_gershgorin=c["mode"]["gershgorin"], zeta=c["zeta"],
                dt_predicted=c["limit"], dt_safe=c["limit_safe"])


def cloth_sweeps(config: dict) -> list[dict]:
    """Rows of the sweeps: sweep ("stiffness", "stiffness_frame", "mass_ratio", "dt_free",
    "dt_hanging"), integrator, value (k [N/m] or ratio), omega_power / omega_gershgorin [rad/s],
    zeta, dt_predicted / dt_safe [s], and either dt [s] with failed_at (step or None) and, for
    implicit Euler, cg_mean / cg_max, or dt_measured [s] (inf: stable up to h·ω = TOP)."""
    n, steps, rows = config["cloth"], config["cloth_steps"], []
    for name in integrator_names():
        sim = Simulation(cloth_scene(name, n))
        for sweep, dt in (("stiffness", CLOTH["dt"]), ("stiffness_frame", CLOTH["frame_dt"])):
            for ks in config["ks"]:
                sim.springs.ks.from_numpy(np.full(sim.springs.count, ks))  # k_s is a field: no recompile
                sim.set_dt(dt)
                rows.append(dict(sweep=sweep, integrator=name, value=ks, **_predicted(sim), **cloth_run(sim, dt, steps)))
        for ratio in config["ratios"]:
            sim = Simulation(cloth_scene(name, n, ratio=ratio))
            rows.append(dict(sweep="mass_ratio", integrator=name, value=ratio, **_predicted(sim),
                             **cloth_run(sim, CLOTH["dt"], steps)))
        for hanging in (False, True):
            sim = Simulation(cloth_scene(name, n, hanging=hanging, kd=CLOTH["kd"] if hanging else 0.0))
            p = _predicted(sim)
            omega = p["omega_power"]
            measured = bisect(lambda h: cloth_fails(sim, h / omega, steps) is not None, 1e-3, 4.0) / omega
            rows.append(dict(sweep="dt_hanging" if hanging else "dt_free", integrator=name, value=CLOTH["ks"], **p,
                             dt_measured=measured))
    return rows


# -- output ---------------------------------------------------------------------------------
def _g(x, spec=".3g"):
    if x is None:
        return "—"
    if isinstance(x, float) and math.isinf(x):
        return "∞"
    if isinstance(x, float) and math.isnan(x):
        return "—"
    return format(x, spec)


def _at_least(x, top: float) -> str:
    """A measured limit; inf (stable up to the bisection's top) as "≥ top"."""
    return f"≥ {top:.4g}" if isinstance(x, float) and math.isinf(x) else _g(x, ".4g")


def _fixed_dt_table(rows, sweep: str, label: str) -> list[str]:
    mine = [r for r in rows if r["sweep"] == sweep]
    names = list(dict.fromkeys(r["integrator"] for r in mine))
    values = list(dict.fromkeys(r["value"] for r in mine))
    lines = [f"| {label} | ω_max power / Gershgorin [rad/s] | ζ | " + " | ".join(names) + " |",
             "|---:|---|---:|" + "---|" * len(names)]
    for value in values:
        cells = {r["integrator"]: r for r in mine if r["value"] == value}
        first = next(iter(cells.values()))
        out = []
        for name in names:
            r = cells[name]
            predicted_ok = r["dt"] <= r["dt_predicted"]
            seen = "ok" if r["failed_at"] is None else f"fail@{r['failed_at']}"
            cg = f", CG {r['cg_mean']:.0f}/{r['cg_max']}" if r.get("cg_mean") is not None else ""
            out.append(f"{seen} (pred {'ok' if predicted_ok else 'fail'}, dt≤{_g(r['dt_predicted'])}{cg})")
        lines.append(f"| {_g(value)} | {first['omega_power']:.4g} / {first['omega_gershgorin']:.4g} | {_g(first['zeta'])} | "
                     + " | ".join(out) + " |")
    return lines


def markdown(spring_rows, cloth_rows, config, machine: str, seconds: float) -> str:
    n, steps = config["cloth"], config["cloth_steps"]
    ns = config["spring_steps"]
    lines = ["# Stability: step limits beside linear theory\n", f"Machine: {machine}; git {git_revision()}; run took {seconds:.0f} s.\n",
             "## 1-D spring, largest stable h·ω\n",
             f"Unstable: energy above {ENERGY_FACTOR:g}× its start within N steps. Theory: eigenvalues of the one-step "
             "map in the unit disc (stability.theory_limit; 0 = unstable at every step, ∞ = no limit). Bisection to 0.1 %.\n",
             "| integrator | ζ | theory | " + " | ".join(f"measured, N = {k}" for k in ns) + " |",
             "|---|---:|---:|" + "---:|" * len(ns)]
    for r in spring_rows:
        cells = [("not in engine" if r[f"measured_{k}"] is None else _at_least(r[f"measured_{k}"], TOP)) for k in ns]
        lines.append(f"| {r['integrator']} | {r['zeta']:g} | {_g(r['theory'], '.4g')} | " + " | ".join(cells) + " |")
    lines += ["\nWhere theory says 0 (explicit Euler, midpoint at ζ = 0), every step grows the energy, and the measured "
              "value is only how long the growth takes to reach 100×: it shrinks as N grows. "
              f"\"≥ {TOP:g}\": stable at every step tried, up to the bisection's top h·ω = {TOP:g}.\n",
              f"## Cloths ({n} × {n} particles, 1 m wide, structural + shear + bend springs, mean mass {CLOTH['mass']} kg, "
              f"k_d = {CLOTH['kd']} N·s/m, top row pinned, gravity; {steps} steps; fail = watchdog: non-finite or |x| > {CLOTH['limit']:g} m)\n",
              "Prediction: stability.stable_dt_for, i.e. the theory limit at the fastest mode's damping ratio over the "
              "power-iteration ω_max of the initial state; the safe step uses Gershgorin's bound instead.\n",
              f"### Stiffness sweep (dt = {CLOTH['dt']:g} s)\n"]
    lines += _fixed_dt_table(cloth_rows, "stiffness", "k [N/m]")
    lines += ["\n### Stiffness sweep at the frame step (dt = 1/60 s, one step per frame)\n",
              "Implicit Euler: CG iterations per step, mean/most, beside its verdict (cg_tolerance 1e-6).\n"]
    lines += _fixed_dt_table(cloth_rows, "stiffness_frame", "k [N/m]")
    lines += [f"\n### Mass-ratio sweep (checkerboard heavy/light, k = {CLOTH['ks']:g} N/m, dt = {CLOTH['dt']:g} s)\n"]
    lines += _fixed_dt_table(cloth_rows, "mass_ratio", "ratio")
    lines += [f"\n### dt sweep: measured largest stable dt (bisection, 0.1 %), k = {CLOTH['ks']:g} N/m\n",
              "free: two top corners pinned, no gravity, undamped, 1 mm/s in-plane jiggle (the linear regime); "
              "hanging: as above (top row pinned, gravity, damped).\n",
              "| cloth | integrator | ω_max power / Gershgorin [rad/s] | ζ | predicted dt [s] | Gershgorin-safe dt [s] | measured dt [s] | measured / predicted |",
              "|---|---|---|---:|---:|---:|---:|---:|"]
    for r in (r for r in cloth_rows if r["sweep"].startswith("dt_")):
        ratio = r["dt_measured"] / r["dt_predicted"] if 0 < r["dt_predicted"] < math.inf else math.nan
        lines.append(f"| {r['sweep'][3:]} | {r['integrator']} | {r['omega_power']:.4g} / {r['omega_gershgorin']:.4g} | {_g(r['zeta'])} "
                     f"| {_g(r['dt_predicted'], '.4g')} | {_g(r['dt_safe'], '.4g')} | {_at_least(r['dt_measured'], TOP / r['omega_power'])} "
                     f"| {_g(ratio, '.3f')} |")
    return "\n".join(lines) + "\n"


def bench_stability(out_dir, quick: bool = False) -> dict:
    """Run the stability benchmark; write stability.md and two CSVs into out_dir.

    quick=True: fewer damping ratios, sweep values and steps, an 8 × 8 cloth.
    Returns {"spring", "cloth", "markdown", "files"}."""
    runtime.init("cpu")
    config = QUICK if quick else FULL
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    spring_rows = spring_limits(config["zetas"], config["spring_steps"])
    cloth_rows = cloth_sweeps(config)
    text = markdown(spring_rows, cloth_rows, config, machine_line(), time.perf_counter() - start)
    files = [out / "stability.md", out / "stability_1d.csv", out / "stability_cloth.csv"]
    write_result(out, files[0].name, text)  # printed first: a failed write loses no result
    write_csv(files[1], spring_rows)
    write_csv(files[2], cloth_rows)
    return {"spring": spring_rows, "cloth": cloth_rows, "markdown": text, "files": files}


def main(args) -> int:
    """CLI entry: `taichi-particles bench stability [--out DIR] [--quick]`."""
    bench_stability(args.out, quick=getattr(args, "quick", False))  # prints its Markdown
    return 0
