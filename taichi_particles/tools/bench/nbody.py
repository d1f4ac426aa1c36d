"""`taichi-particles bench nbody`: all-pairs gravitation throughput, beside REBOUND's direct summation.

The workload: a Plummer sphere (scene/clusters.py, Hénon units G = M = 1, equal masses, seed 23) of
N = 2,048 … 65,536 stars, gravitation with Plummer softening ε = 0.01, velocity Verlet at dt = 0.001
(forces once per step, first same as last), every pair summed. The figure is pair interactions per
second: N² / (seconds per step), the same count for both sides whatever each evaluates (ours visits
each ordered pair, N(N − 1) a step; REBOUND's serial direct sum visits each unordered pair once and
updates both, N(N − 1)/2), so it compares the time to advance the same system one step.

Timing. Ours: the whole `taichi-particles run` command of a scene file (JSON, the sphere written out)
in a new process, (wall of a 1 + k step run − wall of a 1-step run) / k, k ≈ 4·10⁹ / N² (at least 2),
so start-up, import, loading the scene, JIT (kept apart: a run of each size and precision first fills
the offline cache) and the first force evaluation cancel; on every CPU this process may use, and
once at one size pinned to one CPU (TI_CPU_MAX_NUM_THREADS=1). REBOUND (`pip install rebound`, or the
extra `.[nbody]`) as it measures itself: `sim.gravity = "basic"` (direct summation), integrator
"leapfrog", fixed dt, the same G, softening and sphere (float64, one thread: the pip wheel has no
OpenMP), the wall time of `sim.integrate` over k ≈ 2·10⁹ / N² steps (at least 1), the simulation built
beforehand. Every configuration is sampled once per round, rounds repeated; medians are reported, and
a ratio is the median of the ratios within rounds.

Check. At N = 1,024, 20 steps: ours (f32 and f64, through the same command with --dump) and REBOUND,
each against a numpy float64 integration of its own scheme from the same sphere (ours kick-drift-kick
velocity Verlet, REBOUND's leapfrog drift-kick-drift: the two schemes differ by O(dt²), which the
table states). Positions and velocities after the steps must agree to `TOLERANCE` (relative to the
sphere's rms radius and rms speed), and the total energy (softened, computed alike for every side).
A disagreement is printed and makes the exit status 1.

Options: --repeats R: ⌈R/2⌉ rounds; --quick: one round, N = 1,024, ≈ 10⁹ pair-steps a run;
--particles N: that size alone; --steps S: S extra steps at the first size (others as many pair-steps).
"""
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

from . import git_revision, machine_line, write_csv, write_result
from .md import Ours as SceneRuns
from .md import _dist_version, _num

SIZES, QUICK_SIZES = (2048, 4096, 8192, 16384, 32768, 65536), (1024,)
ONE_CORE_SIZE = 8192
"""the size also timed on one CPU (REBOUND's cores), where it is among the sizes (else the first)"""
G, SOFTENING, DT, SEED = 1.0, 0.01, 1e-3, 23
SHORT_STEPS, MIN_EXTRA = 1, 2
PAIR_BUDGET, QUICK_PAIR_BUDGET = 4e9, 1e9
"""ours: N² × extra steps of a long run over the short one"""
REBOUND_BUDGET, QUICK_REBOUND_BUDGET = 2e9, 2e8
"""REBOUND: N² × steps of one timed sim.integrate"""
CHECK_N, CHECK_STEPS = 1024, 20
TOLERANCE = {"f32": {"x": 1e-5, "v": 1e-5, "E": 1e-6},
             "f64": {"x": 1e-11, "v": 1e-11, "E": 1e-12},
             "REBOUND": {"x": 1e-11, "v": 1e-11, "E": 1e-12}}
"""the check's bounds against the numpy reference of the side's scheme: max |Δx| / rms r, max |Δv| / rms v,
|ΔE| / |E0| (measured: f32 ~1e-6, 5e-7, 1e-8; f64 and REBOUND ~1e-15)"""
GOAL = {"f32": 1e9, "f64": 0.4e9}
"""issue 23: pair interactions per second on this machine, every core"""
NOT_INSTALLED = "REBOUND: not installed (pip install rebound, or pip install -e '.[nbody]')"


# ---------------------------------------------------------------- the system, and its physics in numpy

@lru_cache(maxsize=None)
def cluster(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, v, m) of the benchmark's Plummer sphere of n stars (float64; the same for every side)."""
    from ...scene.clusters import plummer_sphere

    return plummer_sphere(n, rng=np.random.default_rng(SEED))


def scene_dict(n: int, precision: str, steps: int) -> dict:
    """Our scene: the sphere as one particle group, gravitation over every pair."""
    x, v, m = cluster(n)
    return {"simulation": {"dt": DT, "steps": steps, "integrator": "verlet", "precision": precision},
            "particles": [{"position": x.tolist(), "velocity": v.tolist(),
                           "mass": float(m[0]) if np.all(m == m[0]) else m.tolist()}],
            "forces": [{"type": "gravitation", "G": G, "softening": SOFTENING}]}


def accelerations(x: np.ndarray, m: np.ndarray, chunk: int = 512) -> np.ndarray:
    """a_i = −G Σ_j m_j d / (r² + ε²)^{3/2}, d = x_i − x_j, in float64 (rows in chunks: bounded memory)."""
    x = np.asarray(x, np.float64)
    a = np.empty_like(x)
    for lo in range(0, len(x), chunk):
        d = x[lo:lo + chunk, None, :] - x[None, :, :]
        s2 = (d * d).sum(axis=2) + SOFTENING**2
        w = m[None, :] / (s2 * np.sqrt(s2))  # the j = i term has d = 0: no force
        a[lo:lo + chunk] = -G * (w[:, :, None] * d).sum(axis=1)
    return a


def energy(x: np.ndarray, v: np.ndarray, m: np.ndarray, chunk: int = 512) -> float:
    """K + U, U = −G Σ_{i<j} m_i m_j / √(r² + ε²), in float64."""
    x, v = np.asarray(x, np.float64), np.asarray(v, np.float64)
    kinetic = 0.5 * float((m[:, None] * v * v).sum())
    potential = 0.0
    for lo in range(0, len(x), chunk):
        d = x[lo:lo + chunk, None, :] - x[None, :, :]
        inv = 1.0 / np.sqrt((d * d).sum(axis=2) + SOFTENING**2)
        rows = np.arange(lo, min(lo + chunk, len(x)))
        inv[rows - lo, rows] = 0.0
        potential += -0.5 * G * float((m[rows, None] * m[None, :] * inv).sum())
    return kinetic + potential


def reference(n: int, steps: int, scheme: str = "kdk") -> tuple[np.ndarray, np.ndarray]:
    """(x, v) after `steps` steps in numpy float64: "kdk" velocity Verlet (ours), "dkd" leapfrog
    (REBOUND's: drift h/2, kick h, drift h/2)."""
    x, v, m = (np.array(a, np.float64) for a in cluster(n))
    a = accelerations(x, m) if scheme == "kdk" else None
    for _ in range(steps):
        if scheme == "kdk":
            v += 0.5 * DT * a
            x += DT * v
            a = accelerations(x, m)
            v += 0.5 * DT * a
        else:
            x += 0.5 * DT * v
            v += DT * accelerations(x, m)
            x += 0.5 * DT * v
    return x, v


def compare(x, v, ref_x, ref_v, m, e0: float) -> dict:
    """How far a side's end state is from the reference's: max |Δx| / rms r, max |Δv| / rms v, |ΔE| / |E0|."""
    x0, v0, _ = cluster(len(m))
    r_rms, v_rms = math.sqrt(float((x0 * x0).sum(axis=1).mean())), math.sqrt(float((v0 * v0).sum(axis=1).mean()))
    e = energy(x, v, m)
    return {"x": float(np.abs(np.asarray(x, np.float64) - ref_x).max()) / r_rms,
            "v": float(np.abs(np.asarray(v, np.float64) - ref_v).max()) / v_rms,
            "E": abs(e - energy(ref_x, ref_v, m)) / abs(e0), "energy": e, "drift": (e - e0) / abs(e0)}


def disagreements(side: str, c: dict) -> list[str]:
    """What exceeds the side's tolerance (`TOLERANCE`; empty: it agrees)."""
    tol = TOLERANCE[side]
    names = {"x": "positions", "v": "velocities", "E": "energy"}
    return [f"{side}: {names[k]} off by {c[k]:.2e} (within {tol[k]:g})" for k in ("x", "v", "E") if not c[k] <= tol[k]]


# ---------------------------------------------------------------- ours: the whole command

class Ours(SceneRuns):
    """`taichi-particles run` of the sphere's scene, in new processes (bench md's runner, with our scenes)."""

    def scene(self, steps: int, precision: str, n: int) -> Path:
        import json

        path = Path(self.tmp) / f"nbody_{n}_{precision}_{steps}.json"
        if not path.exists():
            path.write_text(json.dumps(scene_dict(n, precision, steps)))
        return path

    def per_step(self, extra: int, precision: str, n: int, cores=None) -> float:
        """Seconds per step: (long run − short run) / extra steps."""
        long = self.wall(SHORT_STEPS + extra, precision, n, cores)
        short = self.wall(SHORT_STEPS, precision, n, cores)
        return (long - short) / extra

    def final_state(self, precision: str, n: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """(x, v) after `steps` steps, from a trajectory of the first and last frames."""
        path = Path(self.tmp) / f"check_{n}_{precision}.npz"
        command = [sys.executable, "-m", "taichi_particles", "run", str(self.scene(steps, precision, n)),
                   "--dump", str(path), "--set", f"output.every={steps}", "--quiet"]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"taichi-particles run failed ({done.returncode}): {done.stderr.strip()[-500:]}")
        data = np.load(path)
        return data["x"][-1], data["v"][-1]


def extra_steps(n: int, budget: float) -> int:
    """Our long run's extra steps at n: about budget / N², at least MIN_EXTRA."""
    return max(MIN_EXTRA, round(budget / n**2))


# ---------------------------------------------------------------- REBOUND

class Rebound:
    """REBOUND's direct summation through its Python module (float64, one thread)."""

    def __init__(self):
        try:
            import rebound
        except ImportError:
            self.ok, self.message = False, NOT_INSTALLED
            return
        self.rebound, self.ok = rebound, True
        self.version = getattr(rebound, "__version__", None) or _dist_version("rebound")
        self.message = f'REBOUND {self.version}: gravity "basic" (direct summation), leapfrog, float64, one thread'

    def simulation(self, n: int):
        """The sphere as a REBOUND simulation: G, softening, dt as ours; direct summation, leapfrog."""
        x, v, m = cluster(n)
        sim = self.rebound.Simulation()
        sim.G, sim.softening, sim.dt = G, SOFTENING, DT
        sim.gravity, sim.integrator = "basic", "leapfrog"
        for k in range(n):
            sim.add(m=float(m[k]))
        sim.set_serialized_particle_data(xyz=np.ascontiguousarray(x), vxvyvz=np.ascontiguousarray(v))
        return sim

    def advance(self, sim, steps: int) -> float:
        """Wall seconds of `sim.integrate` over exactly `steps` fixed steps (checked by steps_done)."""
        before = sim.steps_done
        t0 = time.perf_counter()
        sim.integrate(sim.t + (steps - 0.5) * sim.dt, exact_finish_time=0)
        wall = time.perf_counter() - t0
        if sim.steps_done - before != steps:
            raise RuntimeError(f"REBOUND took {sim.steps_done - before} steps, not {steps}")
        return wall

    @staticmethod
    def state(sim) -> tuple[np.ndarray, np.ndarray]:
        x, v = np.zeros((sim.N, 3)), np.zeros((sim.N, 3))
        sim.serialize_particle_data(xyz=x, vxvyvz=v)
        return x, v


# ---------------------------------------------------------------- the benchmark

def parse_sizes(particles: int | None, quick: bool) -> tuple[int, ...]:
    if particles:
        return (int(particles),)
    return QUICK_SIZES if quick else SIZES


def agreement(ours: Ours, reb: Rebound, n: int = CHECK_N, steps: int = CHECK_STEPS) -> dict:
    """The check (module docstring): each side's distance from the numpy reference after `steps` steps."""
    x0, v0, m = cluster(n)
    e0 = energy(x0, v0, m)
    refs = {scheme: reference(n, steps, scheme) for scheme in ("kdk", "dkd")}
    rows, failures = [], []
    sides = [(p, "kdk", lambda p=p: ours.final_state(p, n, steps)) for p in ("f32", "f64")]
    if reb.ok:
        def rebound_side():
            sim = reb.simulation(n)
            reb.advance(sim, steps)
            return reb.state(sim)
        sides.append(("REBOUND", "dkd", rebound_side))
    for side, scheme, final in sides:
        c = compare(*final(), *refs[scheme], m, e0)
        bad = disagreements(side, c)
        failures += bad
        rows.append({"table": "check", "side": "REBOUND f64" if side == "REBOUND" else f"ours {side}", "n": n,
                     "steps": steps, "reference": scheme, "E0": e0, "energy": c["energy"], "drift": c["drift"],
                     "dx": c["x"], "dv": c["v"], "dE": c["E"], "tolerance": TOLERANCE[side],
                     "verdict": "agree" if not bad else "; ".join(bad)})
    between = compare(*refs["dkd"], *refs["kdk"], m, e0)  # how far the two schemes themselves drift apart
    return {"rows": rows, "failures": failures, "e0": e0, "schemes": between}


def bench_nbody(quick: bool = False, repeats: int = 7, particles: int | None = None, steps: int | None = None,
                check_n: int = CHECK_N) -> dict:
    sizes = parse_sizes(particles, quick)
    budget = steps * sizes[0] ** 2 if steps else (QUICK_PAIR_BUDGET if quick else PAIR_BUDGET)
    reb_budget = QUICK_REBOUND_BUDGET if quick else REBOUND_BUDGET
    rounds = 1 if quick else max(1, (repeats + 1) // 2)
    allowed = sorted(os.sched_getaffinity(0))
    one, every = {allowed[0]}, len(allowed)
    one_core_n = ONE_CORE_SIZE if ONE_CORE_SIZE in sizes else sizes[0]
    notes = []
    with tempfile.TemporaryDirectory() as tmp_name:
        ours, reb = Ours(Path(tmp_name)), Rebound()
        print(reb.message, flush=True)
        notes.append(reb.message)
        check = agreement(ours, reb, check_n)
        configs = []  # (side, precision, cores, n, sample)
        sims = {}
        for n in sizes:
            if reb.ok:
                sims[n] = reb.simulation(n)
                k = max(1, round(reb_budget / n**2))
                configs.append(("REBOUND", "f64", 1, n, f"{k} (sim.integrate)",
                                lambda n=n, k=k: reb.advance(sims[n], k) / k))
            for precision in ("f32", "f64"):
                extra = extra_steps(n, budget)
                configs.append(("ours", precision, every, n, f"{SHORT_STEPS + extra} − {SHORT_STEPS}",
                                lambda p=precision, n=n, e=extra: ours.per_step(e, p, n)))
                if every > 1 and n == one_core_n:
                    configs.append(("ours", precision, 1, n, f"{SHORT_STEPS + extra} − {SHORT_STEPS}",
                                    lambda p=precision, n=n, e=extra: ours.per_step(e, p, n, one)))
        for side, precision, cores, n, _, _ in configs:  # JIT into the offline cache, outside any timing
            if side == "ours":
                ours.wall(SHORT_STEPS, precision, n, one if cores == 1 else None)
        samples = {c[:4]: [] for c in configs}
        for _ in range(rounds):
            for side, precision, cores, n, _, sample in configs:
                samples[side, precision, cores, n].append(sample())
        rows = []
        for side, precision, cores, n, timed, _ in configs:
            s = samples[side, precision, cores, n]
            per_step = statistics.median(s)
            row = {"table": "main", "side": side, "precision": precision, "cores": cores, "n": n,
                   "pairs_per_step": n * n, "steps": timed, "ms_per_step": per_step * 1e3,
                   "G_pairs_per_s": n * n / per_step / 1e9 if per_step > 0 else None, "ratio": None, "rounds": len(s)}
            beside = samples.get(("REBOUND", "f64", 1, n))
            if side == "ours" and beside:
                row["ratio"] = statistics.median(t / o for o, t in zip(s, beside)) if min(s) > 0 else None
            rows.append(row)
    goals = {}
    for precision, goal in GOAL.items():
        mine = [r for r in rows if r["side"] == "ours" and r["precision"] == precision and r["cores"] == every]
        low = [r["n"] for r in mine if not (r["G_pairs_per_s"] or 0) * 1e9 >= goal]
        goals[precision] = {"goal": goal, "met": not low, "below": low,
                            "lowest": min((r["G_pairs_per_s"] or 0 for r in mine), default=None)}
    return {"rows": rows, "check": check, "failures": check["failures"], "notes": notes, "rounds": rounds,
            "every": every, "goals": goals, "rebound": reb.message, "sizes": sizes}


def goal_line(goals: dict, every: int) -> str:
    parts = []
    for precision, g in goals.items():
        verdict = "met" if g["met"] else f"not met at N = {', '.join(f'{n:,}' for n in g['below'])}"
        lowest = f"; lowest {g['lowest']:.2f}" if g["lowest"] is not None else ""
        parts.append(f"{precision} ≥ {g['goal'] / 1e9:g} G pairs/s: {verdict}{lowest}")
    return f"Goal (issue 23, ours on {every} core{'s' if every != 1 else ''}): " + "; ".join(parts) + "."


def markdown(result: dict, repeats_note: str) -> str:
    r = result
    lines = [f"All-pairs gravitation (a Plummer sphere, G = M = 1, ε = {SOFTENING:g}, dt = {DT:g}, equal masses): "
             f"pair interactions per second = N² / (seconds per step). Ours is `taichi-particles run` of the scene end "
             f"to end, long run − short run; REBOUND's is the wall time of `sim.integrate` (direct summation, leapfrog); "
             f"medians of {r['rounds']} round{'s' if r['rounds'] != 1 else ''} {repeats_note} "
             f"(git {git_revision()}; {machine_line()}).", "", *(f"- {note}" for note in r["notes"]), "",
             "| side | precision | cores | N | pairs/step (N²) | steps timed | ms/step | G pairs/s | ours / REBOUND (pairs/s) |",
             "|---|---|---:|---:|---:|---|---:|---:|---:|"]
    for row in r["rows"]:
        lines.append(f"| {row['side']} | {row['precision']} | {row['cores']} | {row['n']:,} | {row['pairs_per_step']:,} "
                     f"| {row['steps']} | {_num(row['ms_per_step'], 2)} | {_num(row['G_pairs_per_s'], 3)} "
                     f"| {_num(row['ratio'], 2, '×')} |")
    lines += ["", goal_line(r["goals"], r["every"]), ""]
    c = r["check"]
    first = c["rows"][0]
    s = c["schemes"]
    lines += [f"Check (N = {first['n']:,}, {first['steps']} steps from the same sphere, E0 = {c['e0']:.10f}): each side "
              f"against a numpy float64 integration of its own scheme (kdk: velocity Verlet, ours; dkd: leapfrog, "
              f"REBOUND's), max |Δx| / rms r, max |Δv| / rms v, |ΔE| / |E0|. The two schemes themselves end "
              f"{s['x']:.1e}, {s['v']:.1e}, {s['E']:.1e} apart.", "",
              "| side | reference | E after | drift (E − E0)/abs(E0) | max Δx | max Δv | ΔE | tolerance (x, v, E) | verdict |",
              "|---|---|---:|---:|---:|---:|---:|---|---|"]
    for row in c["rows"]:
        tol = row["tolerance"]
        verdict = "agree" if row["verdict"] == "agree" else f"**{row['verdict']}**"
        lines.append(f"| {row['side']} | {row['reference']} | {row['energy']:.10f} | {row['drift']:.2e} | {row['dx']:.2e} | {row['dv']:.2e} "
                     f"| {row['dE']:.2e} | {tol['x']:g}, {tol['v']:g}, {tol['E']:g} | {verdict} |")
    return "\n".join(lines) + "\n"


def main(args) -> int:
    quick = getattr(args, "quick", False)
    repeats = getattr(args, "repeats", 7)
    result = bench_nbody(quick, repeats, getattr(args, "particles", None), getattr(args, "steps", None))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    check = [{k: v for k, v in row.items() if k != "tolerance"} for row in result["check"]["rows"]]
    write_csv(out / "nbody.csv", result["rows"] + check)
    write_result(out, "nbody.md", markdown(result, f"(--repeats {repeats}{', --quick' if quick else ''})"))
    if result["failures"]:
        print("error: the check failed: " + "; ".join(result["failures"]), file=sys.stderr)
        return 1
    return 0
