"""Benchmarks behind `taichi-particles bench WHAT`. Each writes Markdown (and CSV) under --out."""
import platform
import subprocess
import sys
from datetime import date
from pathlib import Path

from ...errors import OUTPUT_FAULT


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
    """The package's checkout's short commit hash (from wherever the command runs), or "unknown"."""
    try:
        done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=5,
                              cwd=Path(__file__).parent)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return done.stdout.strip() or "unknown"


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
    """`taichi-particles bench WHAT`: the exit status. A bad --out is refused before anything
    runs (an OutputPathError, exit 2); a write that fails afterwards (disk full) is one line and exit
    status 4, the results already printed to standard output."""
    from ...io.paths import output_error, writable_folder
    from . import (  # cloth imports warp only when it runs
        accuracy,
        cloth,
        core,
        emitters,
        export,
        flock,
        implicit,
        md,
        memory,
        nbody,
        render,
        stability,
        sweep,
        tune,
        water,
    )

    runners = {"core": core.main, "render": render.main, "accuracy": accuracy.main, "stability": stability.main,
               "memory": memory.main, "cloth": cloth.main, "implicit": implicit.main, "emitters": emitters.main,
               "export": export.main, "sweep": sweep.main, "md": md.main,
               "nbody": nbody.main, "flock": flock.main, "water": water.main, "tune": tune.main}
    writable_folder(args.out, "benchmark")  # before minutes of measuring, not after
    try:
        return runners[what](args)
    except OSError as err:
        if err.filename is None:
            raise
        print(f"error: {output_error(err.filename, err)}", file=sys.stderr)
        return OUTPUT_FAULT
