"""A tune's files in --out DIR: trials.csv, best.toml, history.png (pareto.png), sheet.mp4.

trials.csv: one row per trial, in trial order: `trial`, then the columns of a sweep's sweep.csv
(the tuned paths, seed, version, backend, status, the metrics, wall_s) with `objective` (the
weighted sum of the goals' errors; empty unless ok), `pareto` (with --pareto: 1 on the front)
and `reason` (why a trial was pruned: the watchdog's message) before wall_s. Rewritten after
every trial (sweep/manifest.py), so Ctrl-C keeps the rows done.
"""
from __future__ import annotations

import warnings
from pathlib import Path

from ...io.paths import atomic_output
from ..sweep import manifest
from ..sweep.worker import RunResult


def columns(params, metrics: list[str], pareto: bool) -> list[str]:
    sweep = manifest.columns([p.path for p in params], metrics)
    extra = ["objective", *(["pareto"] if pareto else []), "reason"]
    return ["trial", *sweep[:-1], *extra, sweep[-1]]


def row(problem, number: int, values: dict, backend: str, result: RunResult, objective, version: str) -> dict:
    """The trials.csv row of a trial (sweep.csv's row plus the trial number, objective and reason)."""
    out = manifest.row(problem.combination(number, values), problem.seed, version, backend, result, problem.metrics)
    out.update(trial=str(number), objective="" if objective is None else repr(float(objective)),
               reason=result.message.splitlines()[0] if result.message else "")
    return out


def write_best(path: Path, table: dict) -> Path:
    """best.toml: the scene's table with the best values written in (a scene file, ready to run)."""
    import tomli_w

    text = tomli_w.dumps({k: v for k, v in table.items() if v != []})
    with atomic_output(path, fsync=False) as partial:
        partial.write_text("# written by taichi-particles tune: the scene with the best trial's values\n" + text)
    return path


def write_history(path: Path, study, target=None, target_name: str = "objective") -> Path:
    """history.png: each finished trial's objective and the best so far (Optuna's own plot)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from optuna.visualization.matplotlib import plot_optimization_history

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Optuna's matplotlib plots are marked experimental
        ax = plot_optimization_history(study, target=target, target_name=target_name)
    if _positive(ax):
        ax.set_yscale("log")
    ax.figure.set_size_inches(6.4, 4.2)
    ax.figure.savefig(path, dpi=100, bbox_inches="tight")  # the legend sits outside the axes
    plt.close(ax.figure)
    return path


def _positive(ax) -> bool:
    """Whether every plotted objective is > 0 (then a log scale shows the convergence)."""
    import numpy as np

    ys = [y for line in ax.get_lines() for y in np.asarray(line.get_ydata(), float)]
    ys += [y for c in ax.collections for y in np.asarray(c.get_offsets(), float)[:, 1]]
    return bool(ys) and min(ys) > 0


def write_front(path: Path, study, names: list[str]) -> Path:
    """pareto.png (--pareto): the goals' errors of every trial, the front marked (Optuna's plot; the
    first two goals when there are more)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from optuna.visualization.matplotlib import plot_pareto_front

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ax = plot_pareto_front(study, target_names=names[:3] if len(names) <= 3 else names[:2],
                               targets=None if len(names) <= 3 else (lambda t: t.values[:2]))
    ax.figure.savefig(path, dpi=100)
    plt.close(ax.figure)
    return path


def write_sheet(path: Path, problem, best: list, tile: tuple, renderer: str, fps: float) -> Path | None:
    """sheet.mp4: the best trials run again with tiles (sweep/sheet.py), best first, each labelled
    "#N kd=…, …". best: [(trial number, values)]. None when nothing was drawn."""
    import shutil
    import tempfile

    import numpy as np

    from ..sweep import sheet
    from ..sweep.worker import Workspace, run_task

    folder = Path(tempfile.mkdtemp(prefix=".tiles-", dir=path.parent))
    frames, labels, space = {}, {}, Workspace(problem.tune_id + "-sheet")
    try:
        for rank, (number, values) in enumerate(best):
            result = run_task(problem.task(number, values, tile=tile, renderer=renderer), space).runs[0]
            labels[rank] = f"#{number} " + problem.combination(number, values).label()
            if result.frames is not None:
                frames[rank] = folder / f"{rank:04d}.npy"
                np.save(frames[rank], result.frames)
        written = sheet.write_sheet(path, frames, labels, (tile[1], tile[0]), fps)
    finally:
        space.close()
        shutil.rmtree(folder, ignore_errors=True)
    return path if written else None
