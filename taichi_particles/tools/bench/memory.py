"""`taichi-particles bench memory`: peak resident memory of a long run that streams
its frames to .h5, beside the same run recording nothing.

Each run is its own process (`taichi-particles run ... --quiet`); its peak
resident set size comes from the kernel (os.wait4's ru_maxrss), so the figure
is the whole command's, start-up and JIT included.
"""
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import git_revision, machine_line, write_result

SCENE = """[simulation]
dt = 1e-3
steps = {steps}
[[particles]]
count = {n}
box = [[-1, 0, -1], [1, 2, 1]]
[[forces]]
type = "gravity"
[[colliders]]
type = "plane"
[output]
every = 1
"""


def peak_rss(argv: list[str]) -> tuple[float, float]:
    """(peak resident memory [MiB], wall time [s]) of a command run to completion."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited with status {proc.returncode}")
    return usage.ru_maxrss / 1024, time.perf_counter() - t0


def measure(n: int, steps: int, folder: Path) -> dict:
    scene = folder / "scene.toml"
    scene.write_text(SCENE.format(n=n, steps=steps))
    run = [sys.executable, "-m", "taichi_particles", "run", str(scene), "--quiet"]
    none_mb, none_s = peak_rss(run)
    dump = folder / "traj.h5"
    h5_mb, h5_s = peak_rss(run + ["--dump", str(dump)])
    size = dump.stat().st_size
    dump.unlink()
    return {"particles": n, "frames": steps + 1, "none_mb": none_mb, "h5_mb": h5_mb, "ratio": h5_mb / none_mb,
            "written_gb": size / 1e9, "none_s": none_s, "h5_s": h5_s}


def main(args) -> int:
    n, steps = args.particles or 100_000, args.steps or 1000
    with tempfile.TemporaryDirectory(dir=args.out if Path(args.out).is_dir() else None) as tmp:
        r = measure(n, steps, Path(tmp))
    text = (f"Peak resident memory of `taichi-particles run` (git {git_revision()}; {machine_line()}):\n\n"
            "| run | particles | frames recorded | written | peak RSS | wall time |\n|---|---:|---:|---:|---:|---:|\n"
            f"| no output | {r['particles']:,} | 0 | — | {r['none_mb']:.0f} MiB | {r['none_s']:.1f} s |\n"
            f"| `--dump traj.h5` | {r['particles']:,} | {r['frames']:,} | {r['written_gb']:.2f} GB "
            f"| {r['h5_mb']:.0f} MiB ({r['ratio']:.2f}×) | {r['h5_s']:.1f} s |\n")
    write_result(args.out, "memory.md", text)
    return 0
