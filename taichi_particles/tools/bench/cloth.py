"""`taichi-particles bench cloth`: our cloth step against NVIDIA Warp's, on the CPU.

Warp's cloth benchmark workload (warp/examples/benchmarks/benchmark_cloth.py),
both sides written from its definition: a dim × dim grid, spacing 0.1 m, mass
0.1 kg, the two top corners fixed, stretch springs to (x±1, y±1), bend springs
to (x±2, y±2), shear springs along both diagonals, k = 1000 N/m, damping
10 N·s/m, semi-implicit Euler, g = −9.81 m/s², 60 frames per second of 16
substeps each. Ours is a Scene built through `meshes.add_cloth`, frozen
(`Simulation(scene, tunable=False)`) and advanced with `Simulation.step`; Warp's
is bench/warp_cloth.py (spring forces with atomic adds, then integration: two
`wp.launch` per substep).

Per dim, both sides are built and warmed (first calls, JIT included, timed
apart), then whole frames are timed in runs of `frames` frames, the two sides
alternating run by run; medians are reported, and the ratio is the median of
the ratios of neighbouring runs (the machine's speed drifts). Both sides then
simulate 1 s from the start; their mean heights must agree to 3 digits.
"""
import statistics
import sys
import time

import numpy as np

from ... import runtime
from . import git_revision, machine_line, write_csv, write_result

SPACING, MASS, K, DAMPING, G = 0.1, 0.1, 1000.0, 10.0, -9.81
"""the workload: [m], [kg], [N/m], [N·s/m], [m/s²]"""
FPS, SUBSTEPS = 60, 16
DIMS = (32, 64, 128, 256)
TARGET_RUN_S = 0.05
"""each timed run lasts about this long (whole frames, at least one)"""
HEIGHT_DIGITS = 3
"""significant digits the two sides' mean heights must share after 1 s"""


def our_scene(dim: int):
    """The workload as a Scene (one frame per step, 16 substeps per frame), grid from meshes.add_cloth."""
    from ...scene import Scene
    from ...scene.builders import add_cloth

    scene = Scene.create(dt=1.0 / FPS, steps=FPS, integrator="symplectic_euler", substeps=SUBSTEPS)
    add_cloth(scene, nx=dim, ny=dim, spacing=SPACING, ks=K, kd=DAMPING, mass=MASS, pinned="top_corners")
    scene.add_force("gravity", g=[0, G, 0])
    return scene


class Ours:
    """Our side: a frozen Simulation of the workload; `frame(k)` steps k frames."""

    def __init__(self, dim: int):
        from ...engine.simulation import Simulation

        self.sim = Simulation(our_scene(dim), tunable=False)

    def reset(self) -> None:
        self.sim.reset()

    def frame(self, count: int = 1) -> None:
        self.sim.step(count)

    def positions(self) -> np.ndarray:
        return self.sim.positions()


def timed(side, frames: int) -> float:
    """Seconds for `frames` frames (both sides return only when the work is done)."""
    t0 = time.perf_counter()
    side.frame(frames)
    return time.perf_counter() - t0


def mean_height(side) -> float:
    """Mean y [m] of all particles after 1 s simulated from the start."""
    side.reset()
    side.frame(FPS)
    return float(np.mean(side.positions()[:, 1], dtype=np.float64))


def agree(a: float, b: float, digits: int = HEIGHT_DIGITS) -> bool:
    """Whether a and b agree to `digits` significant digits: |a − b| ≤ 10^−digits · max(|a|, |b|)."""
    return abs(a - b) <= 10.0 ** -digits * max(abs(a), abs(b))


def measure(dim: int, repeats: int) -> dict:
    from .warp_cloth import WarpCloth

    sides = {}
    first = {}
    t0 = time.perf_counter()
    sides["ours"] = Ours(dim)
    sides["ours"].frame(1)  # builds the fields and compiles the step
    first["ours"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sides["warp"] = WarpCloth(dim, SPACING, MASS, K, DAMPING, G, FPS, SUBSTEPS)
    sides["warp"].frame(1)  # loads (or compiles) the module
    first["warp"] = time.perf_counter() - t0
    for side in sides.values():  # warm: caches, and any second-call work
        side.frame(2)
    # frames per run: about TARGET_RUN_S on the slower side
    slowest = max(timed(side, 1) for side in sides.values())
    frames = max(1, round(TARGET_RUN_S / slowest))
    samples = {name: [] for name in sides}
    for _ in range(repeats):
        for name, side in sides.items():
            samples[name].append(timed(side, frames) / (frames * SUBSTEPS))
    ms = {name: statistics.median(s) * 1e3 for name, s in samples.items()}
    ratio = statistics.median(o / w for o, w in zip(samples["ours"], samples["warp"]))
    heights = {name: mean_height(side) for name, side in sides.items()}
    n = dim * dim
    return {"dim": dim, "particles": n, "springs": sides["warp"].springs, "frames_per_run": frames,
            "repeats": repeats, "ours_ms": ms["ours"], "warp_ms": ms["warp"], "ratio": ratio,
            "ours_Mps": n / ms["ours"] / 1e3, "warp_Mps": n / ms["warp"] / 1e3,
            "ours_height": heights["ours"], "warp_height": heights["warp"],
            "heights_agree": agree(heights["ours"], heights["warp"]),
            "ours_first_s": first["ours"], "warp_first_s": first["warp"],
            "ours_path": "serial" if sides["ours"].sim.system.serial else "parallel"}


def table(rows: list[dict]) -> str:
    lines = ["| dim | particles | springs | ours ms/substep | Warp ms/substep | ours / Warp | ours M particle-substeps/s "
             "| Warp M particle-substeps/s | mean height after 1 s, ours / Warp [m] | build + first frame (JIT) ours / Warp s |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|"]
    for r in rows:
        mark = "" if r["heights_agree"] else " **disagree**"
        lines.append(f"| {r['dim']} | {r['particles']:,} | {r['springs']:,} | {r['ours_ms']:.3f} | {r['warp_ms']:.3f} "
                     f"| {r['ratio']:.2f}× | {r['ours_Mps']:.1f} | {r['warp_Mps']:.1f} "
                     f"| {r['ours_height']:.5f} / {r['warp_height']:.5f}{mark} "
                     f"| {r['ours_first_s']:.2f} / {r['warp_first_s']:.2f} |")
    return "\n".join(lines)


def plot(rows: list[dict], path) -> None:
    """ms per substep against particles, both sides, log-log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r["particles"] for r in rows]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.loglog(n, [r["ours_ms"] for r in rows], "o-", label="taichi_particles (frozen)")
    ax.loglog(n, [r["warp_ms"] for r in rows], "s--", label="NVIDIA Warp (CPU)")
    for r in rows:
        ax.annotate(f"{r['ratio']:.2f}×", (r["particles"], r["ours_ms"]), textcoords="offset points", xytext=(4, -12),
                    fontsize=8)
    ax.set_xlabel("particles (dim²)")
    ax.set_ylabel("ms per substep (median)")
    ax.set_title("Cloth, 16 substeps per frame, float32, CPU")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def parse_dims(text: str | None) -> tuple[int, ...]:
    """--dims "32,64" as (32, 64); each at least 3 (bend springs span two cells)."""
    if not text:
        return DIMS
    dims = tuple(int(part) for part in text.split(","))
    if min(dims) < 3:
        from ...errors import OptionError

        raise OptionError(("--dims",), f"each grid size must be at least 3, got {min(dims)}")
    return dims


def main(args) -> int:
    try:
        import warp  # noqa: F401
    except ImportError:
        print("bench cloth needs NVIDIA Warp: pip install 'taichi_particles[bench]' (warp-lang)", file=sys.stderr)
        return 1
    from pathlib import Path

    dims = parse_dims(getattr(args, "dims", None))
    runtime.init("cpu")
    rows = [measure(dim, args.repeats) for dim in dims]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "cloth.csv", rows)
    plot(rows, out / "cloth.png")
    paths = ", ".join(f"dim {r['dim']} {r['ours_path']}" for r in rows)
    text = (f"Cloth against NVIDIA Warp {warp_version()} on the CPU: ms per substep, medians of {args.repeats} runs "
            f"of whole frames per side, sides alternating (git {git_revision()}; {machine_line()}); "
            f"our step path: {paths}:\n\n{table(rows)}\n")
    write_result(out, "cloth.md", text)
    bad = [r["dim"] for r in rows if not r["heights_agree"]]
    if bad:
        print(f"error: mean heights after 1 s disagree beyond {HEIGHT_DIGITS} digits at dim {bad}", file=sys.stderr)
        return 1
    print(f"mean heights after 1 s agree to {HEIGHT_DIGITS} digits at every dim")
    return 0


def warp_version() -> str:
    import warp

    return warp.config.version
