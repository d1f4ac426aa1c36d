"""What a sweep measures of each run: a registry of metrics, one function each.

A metric maps a finished run (`RunRecord`: its recorded frames and its Simulation at the
end) to one number. Frames are taken every `every` steps and after the last step; only
living particles count. Register another with `@metric(name, unit)` (`integer=True` for a count:
the manifest writes it as a whole number). `plot_metric` picks the plot's metric when --metric
names none: the first of `plot_order(scene)` whose value differs between the runs.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class RunRecord:
    """One run: frames [(step, {"x": (N, 3) [m], "v": (N, 3) [m/s], "alive": (N,) bool})],
    the Simulation after the last step, and its EnergyMeter (made on first use)."""

    frames: list = field(default_factory=list)
    sim: object = None
    meter: object = None

    @property
    def last(self) -> dict:
        return self.frames[-1][1]


@dataclass(frozen=True)
class Metric:
    name: str
    unit: str
    function: object
    doc: str
    integer: bool = False
    """a count: written as a whole number (400, not 400.0)"""


METRICS: dict[str, Metric] = {}
"""name -> Metric, in registration order (the manifest's column order)"""


def metric(name: str, unit: str, integer: bool = False):
    """Register `function(run: RunRecord) -> float` as the metric `name` [unit] (`integer`: a count)."""
    def register(function):
        METRICS[name] = Metric(name, unit, function, (function.__doc__ or "").strip().splitlines()[0], integer)
        return function
    return register


def _alive(frame: dict) -> np.ndarray:
    return np.asarray(frame["alive"], bool)


def _speeds(frame: dict) -> np.ndarray:
    """|v_i| [m/s] of the living particles, in float64."""
    v = np.asarray(frame["v"], np.float64)[_alive(frame)]
    return np.sqrt((v * v).sum(axis=1))


@metric("max_height", "m")
def max_height(run: RunRecord) -> float:
    """Highest height over the run [m]: max over frames k and living i of y_i(t_k) (y is up)."""
    heights = [float(np.max(np.asarray(f["x"])[_alive(f), 1])) for _, f in run.frames if _alive(f).any()]
    return max(heights) if heights else float("nan")


@metric("final_energy", "J")
def final_energy(run: RunRecord) -> float:
    """Total energy at the end [J]: E = Σ ½ m|v|² + Σ_forces U (energy.py; forces without a potential add none)."""
    from ...engine.energy import EnergyMeter

    if run.meter is None:
        run.meter = EnergyMeter(run.sim)
    return float(run.meter.frame(run.last).sum())


@metric("final_speed", "m/s")
def final_speed(run: RunRecord) -> float:
    """Mean speed at the end [m/s]: (1/n) Σ_i |v_i| over the n living particles."""
    s = _speeds(run.last)
    return float(s.mean()) if len(s) else float("nan")


@metric("max_speed", "m/s")
def max_speed(run: RunRecord) -> float:
    """Highest speed over the run [m/s]: max over frames k and living i of |v_i(t_k)|."""
    speeds = [float(_speeds(f).max()) for _, f in run.frames if _alive(f).any()]
    return max(speeds) if speeds else float("nan")


@metric("final_alive", "particles", integer=True)
def final_alive(run: RunRecord) -> float:
    """Living particles at the end: Σ_i alive_i."""
    return float(_alive(run.last).sum())


def show(name: str, value: float) -> str:
    """A metric's value as the manifest writes it: repr (reads back bit for bit), a count as a whole number."""
    value = float(value)
    known = METRICS.get(name)
    if known is not None and known.integer and value.is_integer():
        return str(int(value))
    return repr(value)


def plot_order(scene) -> list[str]:
    """The metrics the sweep's plot prefers for a Scene's contents, best first: emitters make and
    kill particles (final_alive, then final_speed); under gravity things fall and bounce
    (max_height, then final_energy); otherwise the energy and the mean speed (final_energy,
    final_speed); every other metric after those."""
    types = {force.type for force in scene.forces}
    if scene.emitters:
        first = ["final_alive", "final_speed"]
    elif "gravity" in types:
        first = ["max_height", "final_energy"]
    else:
        first = ["final_energy", "final_speed"]
    return [n for n in first if n in METRICS] + [n for n in METRICS if n not in first]


def plot_metric(order: list[str], measured: list[str], results: dict) -> str:
    """The first of `order` among the `measured` names whose value differs between the finished
    runs (`results`: {index: RunResult}) by more than rounding (1e-9 of its size), a metric that
    says something about the sweep; else the first of `order` measured."""
    names = [n for n in order if n in measured] or list(measured)
    for name in names:
        values = {float(r.metrics[name]) for r in results.values() if r.status == "ok" and name in r.metrics}
        values = [v for v in values if np.isfinite(v)]
        if values and max(values) - min(values) > 1e-9 * max(abs(v) for v in values):  # beyond rounding
            return name
    return names[0]


def check_names(names: list[str]) -> list[str]:
    """The metrics asked for, each known; an OptionError naming --metric otherwise."""
    from ...errors import OptionError

    for name in names:
        if name not in METRICS:
            raise OptionError(("--metric",), f"unknown metric {name!r} (choose from: {', '.join(METRICS)})")
    return list(dict.fromkeys(names))
