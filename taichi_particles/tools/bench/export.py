"""`taichi-particles bench export`: seconds per frame to export a 1M-particle frame as vtu, ply,
csv and usd (goal of issue 10: ≤ 1 s per frame), median of --repeats frames.

The frame: N particles (--particles, default 1,000,000), 90% alive, with velocity, age, and
colour and radius stored once, as a run with an emitter records them. vtu, ply and csv are
timed per file as `export` writes it (to a temporary name, fsync, rename); usd is one stage of
--repeats frames, its time (time samples and the one save) divided by the frame count.
"""
from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from . import git_revision, machine_line, write_result


def frame_and_static(n: int, seed: int = 0) -> tuple[dict, dict]:
    """One frame of n particles and the static arrays (color (n, 3), radius (n,), springs (0, 2))."""
    rng = np.random.default_rng(seed)
    frame = {"x": rng.uniform(-5, 5, (n, 3)).astype(np.float32), "v": rng.normal(0, 3, (n, 3)).astype(np.float32),
             "alive": rng.random(n) < 0.9, "age": rng.uniform(0, 2, n).astype(np.float32)}
    static = {"color": rng.random((n, 3)).astype(np.float32), "radius": np.full(n, 0.01, np.float32),
              "springs": np.zeros((0, 2), np.int64)}
    return frame, static


class _Frames:
    """Enough of a TrajectoryData for export_usd: `count` frames 1/30 s apart, each moved
    by 1 mm (USD stores an array equal to an earlier one once: equal frames would flatter it)."""

    def __init__(self, frame, static, count):
        self.frame, self.static, self.count = frame, static, count
        self.t = np.arange(count) / 30.0
        self.frame_keys = tuple(frame)

    def __len__(self):
        return self.count

    def frames(self):
        for k in range(self.count):
            yield {**self.frame, "x": self.frame["x"] + np.float32(1e-3 * k)}


def time_formats(n: int, repeats: int) -> list[dict]:
    """Rows {format, seconds (median per frame), MB per frame, status, note}."""
    from ...io.csv_rows import format_rows
    from ...io.export import write_ply, write_vtu
    from ...io.paths import atomic_output

    frame, static = frame_and_static(n)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)

        def csv_frame(path, frame, static):
            ids = np.flatnonzero(frame["alive"])
            x, v = frame["x"][ids], frame["v"][ids]
            with open(path, "wb") as fh:
                fh.write(format_rows("0,0.0", ids, [x[:, 0], x[:, 1], x[:, 2], v[:, 0], v[:, 1], v[:, 2]]))

        for fmt, write in (("vtu", write_vtu), ("ply", write_ply), ("csv", csv_frame)):
            times = []
            for k in range(repeats):
                path = out / f"frame_{k:05d}.{fmt}"
                t0 = time.perf_counter()
                with atomic_output(path) as part:
                    write(part, frame, static)
                times.append(time.perf_counter() - t0)
                size = path.stat().st_size
                path.unlink()
            rows.append({"format": fmt, "seconds": statistics.median(times), "mb": size / 1e6, "status": "ok"})
        try:
            from ...io.export_usd import export_usd, require_pxr

            require_pxr()
        except Exception as err:  # noqa: BLE001 (usd-core missing: a row saying so)
            rows.append({"format": "usd", "status": "skipped", "note": str(err).split(":")[0]})
        else:
            t0 = time.perf_counter()
            (path,) = export_usd(_Frames(frame, static, repeats), out)
            rows.append({"format": "usd", "seconds": (time.perf_counter() - t0) / repeats,
                         "mb": path.stat().st_size / 1e6 / repeats, "status": "ok"})
    return rows


def table(rows: list[dict], n: int) -> str:
    lines = [f"| format | s per frame ({n:,} slots, 90% alive) | MB per frame | goal ≤ 1 s |", "|---|---:|---:|---|"]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"| {r['format']} | skipped: {r['note']} | | |")
        else:
            lines.append(f"| {r['format']} | {r['seconds']:.2f} | {r['mb']:.0f} | {'met' if r['seconds'] <= 1 else 'missed'} |")
    return "\n".join(lines)


def main(args) -> int:
    n = args.particles or 1_000_000
    repeats = min(args.repeats, 5)
    rows = time_formats(n, repeats)
    text = (f"Export, median of {repeats} frames, each file written as `export` writes it (temporary name, "
            f"fsync, rename; csv: rows formatted by the Taichi kernels of io/csv_kernel.py, first call's JIT "
            f"in the median's sample; usd: {repeats} distinct time samples and one save, divided by {repeats}) "
            f"(git {git_revision()}; {machine_line()}):\n\n{table(rows, n)}\n")
    write_result(args.out, "export.md", text)
    return 0
