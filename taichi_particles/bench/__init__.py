"""Benchmarks behind `taichi-particles bench WHAT`. Each writes Markdown (and CSV) under --out."""
import platform
import subprocess
from datetime import date
from pathlib import Path


def machine_line() -> str:
    """One line naming the machine, for every table."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    import taichi as ti

    version = ".".join(map(str, ti.__version__))
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, taichi {version}, {date.today()}"


def git_revision() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def write_result(out_dir, name: str, text: str) -> Path:
    """Print a benchmark's Markdown and write it to out_dir/name."""
    print(text)
    path = Path(out_dir) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def write_csv(path, rows: list[dict]) -> None:
    """Rows (dicts) as CSV; the columns are every key seen, in first-seen order."""
    import csv

    if not rows:
        return
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)


def run_benchmark(what: str, args) -> int:
    from . import accuracy, cloth, core, emitters, export, implicit, memory, render, stability, sweep  # cloth imports warp only when it runs

    runners = {"core": core.main, "render": render.main, "accuracy": accuracy.main, "stability": stability.main,
               "memory": memory.main, "cloth": cloth.main, "implicit": implicit.main, "emitters": emitters.main,
               "export": export.main, "sweep": sweep.main}
    return runners[what](args)
