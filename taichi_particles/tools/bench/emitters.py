"""`taichi-particles bench emitters`: an emitter's steady state against the core engine.

An emitter scene with a pool of `capacity` slots, rate and lifespan set so that the
steady population is rate × mean lifespan = capacity / 2, with gravity and two over-life
curves (colour and size), is run until settled, then timed step by step beside a core
scene of that many `[[particles]]` (alive, gravity only), the sides alternating run by
run; the ratio is the median of neighbouring runs' ratios (as in `bench core`). Compile
time (the first call) is reported apart.

Where the time goes, each row the one above plus one thing, every one loaded with the
emitter scene's current state before its run (so all see the same occupancy; the rows
without births get their death times moved on by the run's length so nothing dies in it):

    pool      a core scene of the emitter's live range (its slots 0 … high − 1, where every
              living particle is: emitters/emitter.py), the emitter's alive mask, gravity
    aging     + the death test (the death time, a float64 field, against the clock; alive)
    fields    an emitter with rate 0 and no curves: + lifespan, colour and radius fields (mass
              and inv_mass stay constants: one mass, frozen), the pre-step's (empty) plan
    curves    + the over-life pass (colour and size over life)
    emitter   + births (plan and birth pass) and deaths: the scene itself

and the emission passes alone (in their own kernels): the plan (serial slot scan), and the
plan with the birth pass, each timed one substep at a time from the settled state (so its
births take the settled pool's free slots, scattered where particles died, as in the scene's
step; run on, nothing would die in these kernels and every birth would go to the mark).
"""
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import taichi as ti

from ... import runtime
from ...engine.simulation import Simulation
from ...scene import Scene
from . import git_revision, machine_line, write_csv, write_result
from .core import timed

DT = 1.0 / 60.0
LIFESPAN = (1.5, 2.5)
"""[s] uniform range: mean 2 s"""
G = -9.81
COLOR_OVER_LIFE = [[0.0, 1.0, 0.9, 0.5], [0.5, 1.0, 0.4, 0.1], [1.0, 0.3, 0.3, 0.3]]
SIZE_OVER_LIFE = [[0.0, 1.0], [1.0, 0.2]]


def rate_for(capacity: int) -> float:
    """[particles/s] so that rate × mean lifespan = capacity / 2 (50% occupancy)."""
    return capacity / 2 / statistics.mean(LIFESPAN)


def settle_steps(capacity: int) -> int:
    """Steps until settled: the first generation (born before t = max lifespan) is dead by
    2 · max lifespan, and the time to fill the pool at the rate (capacity / rate) has passed."""
    return math.ceil(max(2 * LIFESPAN[1], capacity / rate_for(capacity)) / DT) + 1


def emitter_entry(capacity: int, rate: float | None = None, curves: bool = True) -> dict:
    """The bench emitter: a fountain from a small sphere, 30° spread, 2-4 m/s."""
    entry = dict(capacity=capacity, rate=rate_for(capacity) if rate is None else rate, lifespan=list(LIFESPAN),
                 speed=[2.0, 4.0], spread=30.0, shape={"type": "sphere", "radius": 0.1}, size=0.02)
    if curves:
        entry.update(color_over_life=COLOR_OVER_LIFE, size_over_life=SIZE_OVER_LIFE)
    return entry


def emitter_scene(capacity: int, rate: float | None = None, curves: bool = True) -> Scene:
    scene = Scene.create(dt=DT, steps=0)
    scene.add_force("gravity", g=[0, G, 0])
    scene.add_emitter(**emitter_entry(capacity, rate, curves))
    return scene


def core_scene(alive: int, dead: int = 0, lifespan: float | None = None) -> Scene:
    """`alive` particles with gravity only (the baseline), and `dead` slots after them; with a
    lifespan, the dead slots get twice it, so that the death times differ between slots (a
    field, as in an emitter's pool, not a constant)."""
    scene = Scene.create(dt=DT, steps=0)
    box = [[-1, 0, -1], [1, 2, 1]]
    scene.add_particles(count=alive, box=box, velocity=[0.3, 0.0, 0.0], **({"lifespan": lifespan} if lifespan else {}))
    if dead:
        scene.add_particles(count=dead, box=box, alive=False, **({"lifespan": 2 * lifespan} if lifespan else {}))
    scene.add_force("gravity", g=[0, G, 0])
    return scene


EMITTER_STATE = ("emitted", "base_count", "born", "dropped", "first_full", "base_time", "cursor", "births", "high",
                 "lowest", "free_bits",
                 "birth_slot", "birth_time", "size0", "opacity0")
"""the emitter's device state besides the record (counters, this substep's births, start sizes)"""


def load_from(src: Simulation, dst: Simulation, shift: float = 0.0) -> None:
    """Copy src's record fields that dst also has (the first dst.state.n slots: a core scene
    may hold only the emitter's live range) and, both being emitter scenes, the pool's
    counters and the clock, into dst; death times + shift [s] (so nothing dies for that long;
    a core scene's clock starts at 0, before the emitter's, which only delays deaths more)."""
    for name, field in dst.state.fields.items():
        if name in src.state.fields:
            values = src.state.fields[name].to_numpy()[:dst.state.n]
            field.from_numpy(values + shift if name == "death" and shift else values)
    if src.emitters and dst.emitters:
        a, b = src.emitters[0], dst.emitters[0]
        for name in EMITTER_STATE:
            if getattr(a, name) is not None and getattr(b, name) is not None:
                getattr(b, name).copy_from(getattr(a, name))
        for name in ("base", "ticks", "t0", "t1"):
            getattr(dst.clock, name).copy_from(getattr(src.clock, name))
    dst.step_count = src.step_count
    dst._time_base, dst._base_step = src._time_base, src._base_step  # (Simulation.time_at)


def emission_kernels(sim: Simulation) -> dict:
    """The emission passes of sim's emitter, each substep in one launch: the plan alone
    (serial slot scan) and the plan with the birth pass (pre_step)."""
    e, state, clock, system = sim.emitters[0], sim.state, sim.clock, sim.system

    @ti.kernel
    def plan(step: ti.i64, h: ti.f64):
        clock.begin(h)
        ti.loop_config(serialize=True)
        for _ in range(1):
            e.plan(state, clock.t0[None], clock.t1[None])
        clock.end()

    @ti.kernel
    def plan_birth(step: ti.i64, h: ti.f64):
        clock.begin(h)
        e.pre_step(system, step, h)
        clock.end()

    return {"plan": plan, "plan_birth": plan_birth}


def alive_count(sim: Simulation) -> int:
    return int((sim.state.fields["alive"].to_numpy() != 0).sum())


def measure(capacity: int = 1_000_000, steps: int = 20, repeats: int = 15, profile: bool = True) -> dict:
    """ms per step of the settled emitter scene and of the core baseline (frozen, what
    `taichi-particles run` builds, and tunable), their ratios, births per step, the mean
    population, and (profile) the breakdown of the module docstring."""
    runtime.init("cpu")
    rate = rate_for(capacity)
    live = round(rate * statistics.mean(LIFESPAN))
    sims = {"emitter": Simulation(emitter_scene(capacity), tunable=False),
            "baseline": Simulation(core_scene(live), tunable=False),
            "emitter_tunable": Simulation(emitter_scene(capacity)),
            "baseline_tunable": Simulation(core_scene(live))}
    settle = settle_steps(capacity)
    first = {"emitter": timed(sims["emitter"].step, 1)}
    sims["emitter"].step(settle - 1)
    source = sims["emitter"]
    shift = steps * DT
    loads = {"baseline": lambda s: s.reset(), "baseline_tunable": lambda s: s.reset(),
             "emitter_tunable": None}  # after settling, a copy of the settled scene that runs on by itself
    if profile:
        high = max(int(sims["emitter"].emitters[0].high[None]), 2)  # its live range, slots 0 … high − 1
        sims.update(pool=Simulation(core_scene(high - 1, 1), tunable=False),
                    aging=Simulation(core_scene(high - 1, 1, lifespan=1e6), tunable=False),
                    fields=Simulation(emitter_scene(capacity, rate=0.0, curves=False), tunable=False),
                    curves=Simulation(emitter_scene(capacity, rate=0.0), tunable=False),
                    passes=Simulation(emitter_scene(capacity), tunable=False))
        for name in ("pool", "aging", "fields", "curves"):
            loads[name] = lambda s: load_from(source, s, shift)
        kernels = emission_kernels(sims["passes"])
    load_from(source, sims["emitter_tunable"])
    for name, sim in sims.items():
        if name not in first and name != "passes":
            first[name] = timed(sim.step, 1)  # includes JIT
    runners = {name: (lambda k, step=sim.step: timed(step, k)) for name, sim in sims.items() if name != "passes"}
    """per row: seconds for k steps"""
    if profile:
        passes = sims["passes"]

        def kernel_runner(kernel):
            def run(k):
                """Seconds for k substeps, each launched on the settled state (reloaded, untimed)."""
                seconds = 0.0
                for _ in range(k):
                    load_from(source, passes)
                    ti.sync()
                    t0 = time.perf_counter()
                    kernel(passes.step_count, DT)
                    ti.sync()
                    seconds += time.perf_counter() - t0
                return seconds
            return run

        for name, kernel in kernels.items():
            first[name] = kernel_runner(kernel)(1)
            runners[name] = kernel_runner(kernel)
    samples = {name: [] for name in runners}
    population, born0 = [], source.emitters[0].counts()["born"]
    for _ in range(repeats):
        for name, run in runners.items():
            if loads.get(name):
                loads[name](sims.get(name))
            samples[name].append(run(steps) / steps)
            if name == "emitter":
                population.append(alive_count(source))
    timed_steps = repeats * steps
    births = (source.emitters[0].counts()["born"] - born0) / timed_steps
    ms = {name: statistics.median(s) * 1e3 for name, s in samples.items()}

    def ratio(a, b):
        return statistics.median(x / y for x, y in zip(samples[a], samples[b]))

    result = {"capacity": capacity, "rate": rate, "lifespan": LIFESPAN, "dt": DT, "expected_population": live,
              "population": statistics.mean(population), "births_per_step": births, "settle_steps": settle,
              "steps": steps, "repeats": repeats, "ms": ms, "first_s": first,
              "ratio": {"frozen": ratio("emitter", "baseline"), "tunable": ratio("emitter_tunable", "baseline_tunable")},
              "dropped": source.emitters[0].counts()["dropped"], "load": os.getloadavg()}
    if profile:
        result["plan_share"] = ratio("plan", "emitter")
        result["vs_baseline"] = {name: ratio(name, "baseline") for name in ("pool", "aging", "fields", "curves", "emitter")}
    for sim in sims.values():
        sim.close()
    return result


SCENE_TOML = """[simulation]
dt = {dt!r}
steps = 1
[[forces]]
type = "gravity"
g = [0, {g}, 0]
"""


def toml_value(value) -> str:
    """A TOML value: numbers, strings, booleans and arrays as JSON writes them; tables inline."""
    import json

    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return json.dumps(value)


def scene_toml(scene: Scene) -> str:
    """The bench scenes as a TOML file: gravity, and the emitter or the particle group."""
    text = SCENE_TOML.format(dt=DT, g=G)
    for key in ("emitters", "particles"):
        for entry in scene.model_dump(exclude_none=True)[key]:
            text += f"[[{key}]]\n" + "".join(f"{name} = {toml_value(value)}\n" for name, value in entry.items())
    return text


PROBE = """import os, subprocess, sys, time
t0 = time.perf_counter()
proc = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL)
_, status, usage = os.wait4(proc.pid, 0)
print(os.waitstatus_to_exitcode(status), usage.ru_maxrss / 1024, time.perf_counter() - t0)
"""
"""Runs a command and prints its exit status, peak RSS [MiB] and wall time [s]. Started from
this small process, not from the bench's (Linux counts the forking process's resident set
into a child's ru_maxrss)."""


def peak_rss(argv: list[str]) -> tuple[float, float]:
    """(peak resident memory [MiB], wall time [s]) of a command run to completion."""
    import subprocess

    out = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, check=True).stdout
    status, mib, wall = out.split()
    if int(status) != 0:
        raise RuntimeError(f"{' '.join(argv)} exited with status {status}")
    return float(mib), float(wall)


def whole_command(capacity: int, extra: int, pairs: int) -> dict:
    """`taichi-particles run SCENE.toml --quiet` (a new process, no output) for the emitter scene
    and the baseline: (wall of settle + extra steps − wall of settle steps) / extra, so start-up,
    import, JIT and settling cancel (after a first run that fills the kernel cache); peak RSS of the
    long run. Each pair runs both scenes, alternating; the ratio is the median of the pairs' ratios."""
    settle = settle_steps(capacity)
    live = round(rate_for(capacity) * statistics.mean(LIFESPAN))
    names = ("emitter", "baseline")
    per_step, walls, rss = ({name: [] for name in names} for _ in range(3))
    with tempfile.TemporaryDirectory() as tmp:
        runs = {}
        for name, scene in zip(names, (emitter_scene(capacity), core_scene(live))):
            path = Path(tmp) / f"{name}.toml"
            path.write_text(scene_toml(scene))
            runs[name] = [sys.executable, "-m", "taichi_particles", "run", str(path), "--quiet", "--steps"]
            peak_rss(runs[name] + ["1"])  # fills Taichi's offline cache: every timed run then loads its kernels alike
        for _ in range(pairs):
            for name in names:
                _, short = peak_rss(runs[name] + [str(settle)])
                mib, long = peak_rss(runs[name] + [str(settle + extra)])
                per_step[name].append((long - short) / extra)
                walls[name].append(long)
                rss[name].append(mib)
    out = {name: {"ms": statistics.median(per_step[name]) * 1e3, "wall_s": statistics.median(walls[name]),
                  "rss_mib": max(rss[name]), "steps": settle + extra} for name in names}
    out["ratio"] = statistics.median(e / b for e, b in zip(per_step["emitter"], per_step["baseline"]))
    out["pairs"] = pairs
    out["extra"], out["settle"] = extra, settle
    return out


def table(r: dict) -> str:
    ms, first = r["ms"], r["first_s"]
    lines = ["| scene | slots | alive (mean) | births/step | ms/step | ratio | first call (JIT) s |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for tag, e, b in (("frozen (`run`)", "emitter", "baseline"), ("tunable", "emitter_tunable", "baseline_tunable")):
        lines.append(f"| emitter, {tag} | {r['capacity']:,} | {r['population']:,.0f} | {r['births_per_step']:,.1f} "
                     f"| {ms[e]:.3f} | **{r['ratio'][tag.split()[0]]:.2f}×** | {first[e]:.2f} |")
        lines.append(f"| core baseline, {tag} | {r['expected_population']:,} | {r['expected_population']:,} | 0 "
                     f"| {ms[b]:.3f} | 1 | {first[b]:.2f} |")
    return "\n".join(lines)


ROWS = (("pool", "core scene over the emitter's live range (slots below its mark), its alive mask"),
        ("aging", "+ aging (death time: one float64 read, the death test)"),
        ("fields", "emitter, rate 0, no curves: + lifespan, colour, radius fields, empty plan"),
        ("curves", "+ over-life curves (colour, size)"),
        ("emitter", "+ births and deaths: the bench scene"))


def profile_table(r: dict) -> str:
    ms, base = r["ms"], r["ms"]["baseline"]
    lines = ["| step (frozen) | ms/step | step over baseline | added ms/step |", "|---|---:|---:|---:|",
             f"| core baseline ({r['expected_population']:,} alive) | {base:.3f} | 1 | |"]
    previous = base
    for name, what in ROWS:
        lines.append(f"| {what} | {ms[name]:.3f} | {r['vs_baseline'][name]:.2f}× | {ms[name] - previous:+.3f} |")
        previous = ms[name]
    lines.append(f"| plan alone (serial slot scan, own kernel) | {ms['plan']:.3f} | | {100 * r['plan_share']:.1f}% of the step |")
    lines.append(f"| plan + birth pass (own kernel) | {ms['plan_birth']:.3f} | | birth pass ≈ {ms['plan_birth'] - ms['plan']:.3f} |")
    return "\n".join(lines)


def command_table(c: dict) -> str:
    lines = ["| `taichi-particles run` (no output) | steps | wall | ms/step (steady) | ratio | peak RSS |",
             "|---|---:|---:|---:|---:|---:|"]
    for name in ("emitter", "baseline"):
        x = c[name]
        lines.append(f"| {name} scene | {x['steps']} | {x['wall_s']:.1f} s | {x['ms']:.3f} "
                     f"| {c['ratio']:.2f}× | {x['rss_mib']:.0f} MiB |" if name == "emitter" else
                     f"| {name} scene | {x['steps']} | {x['wall_s']:.1f} s | {x['ms']:.3f} | 1 | {x['rss_mib']:.0f} MiB |")
    return "\n".join(lines)


def main(args) -> int:
    capacity, steps = args.particles or 1_000_000, args.steps or 20
    r = measure(capacity, steps, args.repeats)
    c = whole_command(capacity, 1200, max(3, args.repeats // 5))
    load = ", ".join(f"{x:.2f}" for x in r["load"])
    text = (f"Emitter steady state against the core engine: a pool of {capacity:,} slots, rate {r['rate']:,.0f}/s, "
            f"lifespan U{list(LIFESPAN)} s (population rate × mean lifespan = {r['expected_population']:,}), "
            f"gravity, colour and size over life, dt = 1/60 s, settled for {r['settle_steps']} steps; "
            f"median of {r['repeats']} runs of {steps} steps per side, sides alternating; ratio: median of "
            f"neighbouring runs' ratios (git {git_revision()}; {machine_line()}; load average {load}):\n\n"
            f"{table(r)}\n\nWhere the time goes (frozen; each row loaded with the emitter scene's state):\n\n"
            f"{profile_table(r)}\n\nThe whole command, end to end: (wall of {c['settle']} + {c['extra']} steps − wall "
            f"of {c['settle']} steps) / {c['extra']}, median of {c['pairs']} pairs of runs, the scenes alternating; ratio: "
            f"median of the pairs' ratios:\n\n"
            f"{command_table(c)}\n")
    write_result(args.out, "emitters.md", text)
    row = {"capacity": capacity, "population": r["population"], "births_per_step": r["births_per_step"],
           **{f"{k}_ms": v for k, v in r["ms"].items()}, "ratio_frozen": r["ratio"]["frozen"],
           "ratio_tunable": r["ratio"]["tunable"], "command_ratio": c["ratio"]}
    write_csv(Path(args.out) / "emitters.csv", [row])
    return 0
