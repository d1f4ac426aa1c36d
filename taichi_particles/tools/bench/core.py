"""Core-engine throughput: particle-steps per second beside hand-written kernels.

Both sides run in the same process, alternating run by run, each run from
the same initial state; the ratio (ours / hand-written step time, median of
the ratios of neighbouring runs) is the figure of merit: features a scene
does not use must cost nothing. Compile time is reported apart.
"""
import statistics
import time

import numpy as np
import taichi as ti

from ... import runtime
from ...engine.simulation import Simulation
from ...scene import Scene
from . import git_revision, machine_line, write_result

G, KD, DT = -9.81, 0.1, 1e-3
EPS, KR, KF = 1e-3, 0.5, 0.2
RADIUS = 0.02  # the particles' radius [m] (the scene default): the plane meets their centres RADIUS above it


def scene_for(case: str, n: int) -> Scene:
    scene = Scene.create(dt=DT, steps=0)
    scene.add_particles(count=n, box=[[-1, 0, -1], [1, 2, 1]], velocity=[0.3, 0.0, 0.0], radius=RADIUS)
    scene.add_force("gravity", g=[0, G, 0])
    if case == "gravity+drag+plane":
        scene.add_force("drag", kd=KD)
        scene.add_collider("plane", point=[0, 0, 0], normal=[0, 1, 0], restitution=KR, friction=KF, epsilon=EPS)
    return scene


def hand_written(case: str, n: int, tunable: bool):
    """The same math as a minimal Taichi kernel, written out by hand.

    tunable=True keeps g, k_d and the plane's parameters in 0-d fields and dt
    as an argument, exactly as tunable as the engine; tunable=False compiles
    them in as constants (the compiler then folds g's zero components away).
    """
    x = ti.Vector.field(3, ti.f32, n)
    v = ti.Vector.field(3, ti.f32, n)
    rng = np.random.default_rng(0)
    x.from_numpy((rng.random((n, 3)) * [2, 2, 2] - [1, 0, 1]).astype(np.float32))
    v.from_numpy(np.tile(np.float32([0.3, 0, 0]), (n, 1)))
    g = ti.Vector.field(3, ti.f32, ())
    normal = ti.Vector.field(3, ti.f32, ())
    point = ti.Vector.field(3, ti.f32, ())
    kd, eps, kr, kf = (ti.field(ti.f32, ()) for _ in range(4))
    g[None], kd[None], eps[None], kr[None], kf[None] = [0, G, 0], KD, EPS, KR, KF
    normal[None], point[None] = [0, 1, 0], [0, 0, 0]

    @ti.func
    def params():
        if ti.static(tunable):
            return g[None], kd[None], eps[None], kr[None], kf[None], normal[None], point[None]
        else:
            return ti.Vector([0.0, G, 0.0]), KD, EPS, KR, KF, ti.Vector([0.0, 1.0, 0.0]), ti.Vector([0.0, 0.0, 0.0])

    @ti.kernel
    def gravity(dt_arg: ti.f64):
        for i in range(n):
            dt = ti.cast(dt_arg, ti.f32) if ti.static(tunable) else DT
            gv = params()[0]
            v[i] += gv * dt
            x[i] += v[i] * dt

    @ti.kernel
    def gravity_drag_plane(dt_arg: ti.f64):
        for i in range(n):
            dt = ti.cast(dt_arg, ti.f32) if ti.static(tunable) else DT
            gv, k, e, r, fr, nrm, p = params()
            xi, vi = x[i], v[i]
            f = gv - k * vi  # mass 1
            d, vn, fn = nrm.dot(xi - p) - RADIUS, nrm.dot(vi), nrm.dot(f)
            if ti.abs(d) < e and ti.abs(vn) < e and fn < 0:  # resting contact and friction
                f += -fn * nrm + fr * fn * (vi - vn * nrm)
            vi += f * dt
            xi += vi * dt
            d, vn = nrm.dot(xi - p) - RADIUS, nrm.dot(vi)
            snap = d < 0
            if d < e and vn < 0:  # bounce
                rebound = -r * vn
                if rebound < e:
                    rebound = 0.0
                    snap = True
                vi += (rebound - vn) * nrm
            if snap:
                xi -= d * nrm
            x[i], v[i] = xi, vi

    kernel = gravity if case == "gravity" else gravity_drag_plane
    start = x.to_numpy(), v.to_numpy()

    def reset():
        x.from_numpy(start[0])
        v.from_numpy(start[1])

    return kernel, reset


def timed(step, steps: int) -> float:
    t0 = time.perf_counter()
    step(steps)
    ti.sync()
    return time.perf_counter() - t0


def measure(case: str, n: int, steps: int, repeats: int) -> dict:
    """Ours (tunable, and frozen: parameters compiled in) and both hand-written kernels,
    alternating run by run so machine noise hits all."""
    sim = Simulation(scene_for(case, n))
    frozen = Simulation(scene_for(case, n), tunable=False)
    kernels = {"fields": hand_written(case, n, True), "const": hand_written(case, n, False)}
    resets = {"ours": sim.reset, "frozen": frozen.reset, "fields": kernels["fields"][1], "const": kernels["const"][1]}

    def hand(kernel):
        def run(k):
            for _ in range(k):
                kernel(DT)
        return run

    runners = {"ours": sim.step, "frozen": frozen.step,
               "fields": hand(kernels["fields"][0]), "const": hand(kernels["const"][0])}
    first = {name: timed(run, 1) for name, run in runners.items()}  # includes JIT
    samples = {name: [] for name in runners}
    for _ in range(repeats):
        for name, run in runners.items():
            # Every timed run starts from the same initial state: the plane's
            # branches cost more once particles have landed, so all sides must
            # time the same stretch of the trajectory. (Resetting ours also puts
            # it at step 0, so watchdog checks fall as in a real run.)
            resets[name]()
            samples[name].append(timed(run, steps) / steps)
    ms = {name: statistics.median(s) * 1e3 for name, s in samples.items()}
    # The machine's speed drifts between repeats (shared memory bandwidth), so
    # the ratio is the median of ratios of runs made next to each other.
    ratio = {name: statistics.median(o / h for o, h in zip(samples["ours"], samples[name])) for name in ("fields", "const")}
    ratio["frozen"] = statistics.median(o / h for o, h in zip(samples["frozen"], samples["const"]))
    return {"case": case, "particles": n, "ours_ms": ms["ours"], "fields_ms": ms["fields"], "const_ms": ms["const"],
            "frozen_ms": ms["frozen"], "ratio_frozen": ratio["frozen"],
            "ratio_fields": ratio["fields"], "ratio_const": ratio["const"],
            "ours_Mps": n / ms["ours"] / 1e3, "ours_compile_s": first["ours"], "hand_compile_s": first["fields"]}


def table(rows: list[dict]) -> str:
    lines = ["| scene | particles | ours ms/step | hand, tunable ms/step | ratio | hand, constants ms/step | ratio "
             "| ours frozen ms/step | frozen / hand, constants | ours M particle-steps/s | first call (JIT) ours / hand s |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['case']} | {r['particles']:,} | {r['ours_ms']:.3f} | {r['fields_ms']:.3f} | {r['ratio_fields']:.3f} "
                     f"| {r['const_ms']:.3f} | {r['ratio_const']:.3f} | {r['frozen_ms']:.3f} | {r['ratio_frozen']:.3f} "
                     f"| {r['ours_Mps']:.0f} | {r['ours_compile_s']:.2f} / {r['hand_compile_s']:.2f} |")
    return "\n".join(lines)


SCENE_TOML = """[simulation]
dt = {dt}
steps = 1
[[particles]]
count = {n}
box = [[-1, 0, -1], [1, 2, 1]]
velocity = [0.3, 0.0, 0.0]
[[forces]]
type = "gravity"
g = [0, {g}, 0]
"""


def whole_command(n: int, short: int, long: int, repeats: int, hands: dict) -> dict:
    """`taichi-particles run` end to end (a new process, no output) on the gravity scene:
    (time of a `long`-step run − time of a `short`-step run) / (long − short), so start-up,
    import and JIT cancel. After each pair, each hand kernel in `hands` (name -> (kernel,
    reset)) runs long − short steps here, so every ratio compares runs made side by side;
    the medians are reported."""
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    samples = {"ours": [], **{name: [] for name in hands}}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gravity.toml"
        path.write_text(SCENE_TOML.format(dt=DT, n=n, g=G))

        def wall(steps: int) -> float:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "taichi_particles", "run", str(path), "--quiet", "--steps", str(steps)],
                           check=True, stdout=subprocess.DEVNULL)
            return time.perf_counter() - t0

        for _ in range(repeats):
            samples["ours"].append((wall(long) - wall(short)) / (long - short))
            for name, (kernel, reset) in hands.items():
                reset()
                samples[name].append(timed(lambda k: [kernel(DT) for _ in range(k)], long - short) / (long - short))
    ms = {name: statistics.median(v) * 1e3 for name, v in samples.items()}
    ratio = {name: statistics.median(o / h for o, h in zip(samples["ours"], samples[name])) for name in hands}
    return {"particles": n, "steps": f"{long} − {short}", "ms": ms["ours"], "fields_ms": ms["fields"],
            "const_ms": ms["const"], "ratio_fields": ratio["fields"], "ratio_const": ratio["const"]}


def command_table(r: dict) -> str:
    return ("| command | particles | steps | ms/step | hand, tunable ms/step | ratio | hand, constants ms/step | ratio |\n"
            "|---|---:|---|---:|---:|---:|---:|---:|\n"
            f"| `taichi-particles run` (gravity, no output) | {r['particles']:,} | {r['steps']} | {r['ms']:.3f} "
            f"| {r['fields_ms']:.3f} | {r['ratio_fields']:.3f} | {r['const_ms']:.3f} | {r['ratio_const']:.3f} |")


def main(args) -> int:
    runtime.init("cpu")
    n, steps = args.particles or 1_000_000, args.steps or 100
    rows = [measure(case, n, steps, args.repeats) for case in ("gravity", "gravity+drag+plane")]
    hands = {"fields": hand_written("gravity", n, True), "const": hand_written("gravity", n, False)}
    command = whole_command(n, 100, 1000, max(3, args.repeats // 2), hands)
    text = (f"Core throughput, float32, symplectic Euler, median of {args.repeats} runs of {steps} steps "
            f"(git {git_revision()}; {machine_line()}):\n\n{table(rows)}\n\n"
            f"The whole command, end to end (median of {max(3, args.repeats // 2)} pairs of runs, each followed by "
            f"the hand kernels run for as many steps):\n\n{command_table(command)}\n")
    write_result(args.out, "core.md", text)
    return 0
