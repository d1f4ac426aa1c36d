"""The sweep's manifest, DIR/sweep.csv: one row per combination, in combination order.

Columns: one per swept path (named by the path, e.g. `forces.1.kd`), then `seed`,
`version` (the package's), `backend` (the Taichi arch that ran it), `status`
(ok | blew_up | error), one per metric (empty unless ok), and `wall_s` (the run's wall
time [s]). Numbers are written with Python's repr, which reads back bit for bit; counts
(final_alive) as whole numbers.
The file is rewritten (to a temporary file, then renamed) after every finished run, so an
interrupted sweep leaves the rows done so far.
"""
from __future__ import annotations

import csv
import io
import os
from pathlib import Path

from .grid import show
from .metrics import show as show_metric

FIXED = ("seed", "version", "backend", "status")
WALL = "wall_s"


def columns(paths: list[str], metrics: list[str]) -> list[str]:
    return [*paths, *FIXED, *metrics, WALL]


def row(combo, seed: int, version: str, backend: str, result, metrics: list[str]) -> dict:
    """The manifest row of a combination and its RunResult."""
    values = {path: show(value) for path, value in combo.values.items()}
    values.update(seed=str(seed), version=version, backend=backend, status=result.status)
    for name in metrics:
        values[name] = show_metric(name, result.metrics[name]) if result.status == "ok" else ""
    values[WALL] = f"{result.wall_s:.4f}"
    return values


def write(path: str | Path, header: list[str], rows: dict) -> None:
    """Write `rows` ({combination index: row dict}) sorted by index, atomically."""
    path = Path(path)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=header, lineterminator="\n")
    writer.writeheader()
    for index in sorted(rows):
        writer.writerow(rows[index])
    partial = path.with_name(path.name + ".partial")
    partial.write_text(text.getvalue())
    os.replace(partial, path)


def read(path: str | Path) -> list[dict]:
    """The manifest's rows as dicts of strings."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))
