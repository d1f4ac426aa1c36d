"""The sweep's pictures: the contact-sheet video and the plot of a metric against a parameter.

Sheet: frame k of the video tiles frame k of every run (render/tiles.py, in combination
order, each labelled with its values); a run with fewer frames (it blew up, or its dt is
longer) holds its last one. Plot: DIR/METRIC_vs_PATH.png, the metric against the first
swept path, one line per value of the other paths; runs that did not finish are gaps.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .grid import show


def write_sheet(out: str | Path, frames: dict, labels: dict, tile_shape: tuple, fps: float,
                columns: int | None = None) -> int:
    """Write the contact sheet; frames: {index: path of an (F, h, w, 3) uint8 .npy, or None};
    labels: {index: str}; tile_shape: (h, w). Returns the frames written."""
    from ...render import FrameWriter
    from ...render.tiles import tile

    order = sorted(labels)
    runs = {i: np.load(frames[i], mmap_mode="r") if frames.get(i) else None for i in order}
    count = max((len(r) for r in runs.values() if r is not None), default=0)
    if not count:
        return 0
    blank = np.zeros((*tile_shape, 3), np.uint8)
    with FrameWriter(out, fps=fps) as writer:
        for k in range(count):
            images = [blank if runs[i] is None else np.asarray(runs[i][min(k, len(runs[i]) - 1)]) for i in order]
            writer.write(tile(images, [labels[i] for i in order], columns))
    return count


def _numbers(values) -> np.ndarray | None:
    """The values as floats if all are plain numbers, else None (then plotted as categories)."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.asarray(values, np.float64)
    return None


def plot_path(out_dir: str | Path, metric: str, first_path: str) -> Path:
    return Path(out_dir) / f"{metric}_vs_{first_path}.png"


def write_plot(out: str | Path, axes: list, combos: list, results: dict, metric: str, unit: str,
               integer: bool = False) -> Path:
    """METRIC against the first axis, one line per value of the other axes (a matplotlib PNG).
    results: {combination index: RunResult}; `integer`: a count (whole-number ticks)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first, rest = axes[0], axes[1:]
    xs = _numbers(first.values)
    positions = xs if xs is not None else np.arange(len(first.values), dtype=np.float64)
    lines: dict[tuple, list] = {}
    for combo in combos:
        key = tuple(combo.values[a.path] for a in rest)
        result = results.get(combo.index)
        y = result.metrics.get(metric, np.nan) if result is not None and result.status == "ok" else np.nan
        lines.setdefault(tuple(show(k) for k in key), []).append(y)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=100)
    for key, ys in lines.items():
        label = ", ".join(f"{a.path} = {k}" for a, k in zip(rest, key)) or None
        ax.plot(positions, ys, marker="o", label=label)
    if xs is None:
        ax.set_xticks(positions, [show(v) for v in first.values])
    ax.set_xlabel(first.path)
    ax.set_ylabel(f"{metric} [{unit}]")
    if integer:
        from matplotlib.ticker import MaxNLocator

        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title(f"{metric} against {first.path}")
    ax.grid(alpha=0.3)
    if rest:
        ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return Path(out)
