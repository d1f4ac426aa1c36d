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
"""name -> Metric measured by default (a sweep without --metric), in registration order (the
manifest's column order)"""
ON_REQUEST: dict[str, Metric] = {}
"""name -> Metric measured only when named (--metric, or a tune's --goal)"""


def metric(name: str, unit: str, integer: bool = False, default: bool = True):
    """Register `function(run: RunRecord) -> float` as the metric `name` [unit] (`integer`: a count;
    `default`: measured when --metric names none, else only on request)."""
    def register(function):
        known = Metric(name, unit, function, (function.__doc__ or "").strip().splitlines()[0], integer)
        (METRICS if default else ON_REQUEST)[name] = known
        return function
    return register


def known() -> dict[str, Metric]:
    """Every metric, the default ones first: name -> Metric."""
    return {**METRICS, **ON_REQUEST}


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


@metric("peak_height", "m", default=False)
def peak_height(run: RunRecord) -> float:
    """Highest rise over the run [m]: max over frames k and living i of y_i(t_k) − y₀, y₀ the lowest
    start: the first frame's lowest living particle and every emitter's position (a ball launched
    up from y₀ rises v² / 2g)."""
    starts = [float(e.position[1]) for e in run.sim.scene.emitters]
    first = run.frames[0][1]
    if _alive(first).any():
        starts.append(float(np.min(np.asarray(first["x"])[_alive(first), 1])))
    top = max_height(run)
    return top - min(starts) if starts else float("nan")


@metric("lowest", "m", default=False)
def lowest(run: RunRecord) -> float:
    """Lowest height over the run [m]: min over frames k and living i of y_i(t_k) (the cloth assignment's line)."""
    heights = [float(np.min(np.asarray(f["x"])[_alive(f), 1])) for _, f in run.frames if _alive(f).any()]
    return min(heights) if heights else float("nan")


@metric("mean_sag", "m", default=False)
def mean_sag(run: RunRecord) -> float:
    """Mean drop at the end [m]: (1/n) Σ_i (y_i(0) − y_i(T)) over the n particles living at the start and the end."""
    first, last = run.frames[0][1], run.last
    both = _alive(first) & _alive(last)
    if not both.any():
        return float("nan")
    y0, y1 = (np.asarray(f["x"], np.float64)[both, 1] for f in (first, last))
    return float(np.mean(y0 - y1))


@metric("spread", "m", default=False)
def spread(run: RunRecord) -> float:
    """Horizontal spread at the end [m]: RMS distance in x, z of the living particles from their centroid."""
    xz = np.asarray(run.last["x"], np.float64)[_alive(run.last)][:, [0, 2]]
    if not len(xz):
        return float("nan")
    return float(np.sqrt(((xz - xz.mean(axis=0)) ** 2).sum(axis=1).mean()))


@metric("lifetime", "s", default=False)
def lifetime(run: RunRecord) -> float:
    """Mean life [s]: from the frame a particle is first seen living to the frame it is first seen
    dead (to the end for those still living; resolution: the frame interval), over every life in the run."""
    dt, lives = float(run.sim.dt), []
    born, prev = None, None
    for k, f in run.frames:
        a, t = _alive(f), k * dt
        if born is None:
            born, prev = np.where(a, t, np.nan), a
            continue
        lives.extend(t - born[prev & ~a])
        born = np.where(a & ~prev, t, born)
        prev = a
    end = run.frames[-1][0] * dt
    lives.extend(end - born[prev])
    return float(np.mean(lives)) if lives else float("nan")


@metric("mean_alive", "particles", default=False)
def mean_alive(run: RunRecord) -> float:
    """Living particles in the steady state: the mean of Σ_i alive_i over the frames of the run's second half."""
    half = run.frames[-1][0] / 2
    counts = [float(_alive(f).sum()) for k, f in run.frames if k >= half]
    return float(np.mean(counts))


CLOTH_FPS = 30
"""frames per second the cloth assignment's cost counts per frame"""


def spring_evaluations_per_frame(sim, steps: int) -> float:
    """Spring-term evaluations per frame of 1/CLOTH_FPS s over a run of `steps` steps, with S the springs:
    explicit methods (steps per frame) × substeps × stages × S; implicit Euler Σ over the steps of
    (3 + CG iterations) × S; strain limiting adds (steps per frame) × substeps × iterations × limited edges."""
    from ...engine.passes.strain_limit import StrainLimit

    springs = sim.springs.count if sim.springs is not None else 0
    per_frame = 1.0 / (CLOTH_FPS * sim.dt)  # steps per frame
    if sim.integrator.iterative:  # implicit Euler: counted CG iterations
        per_step = (3 * sim.integrator.solves + sim.integrator.iterations) * springs / max(steps, 1)
    else:
        per_step = sim.system.substeps * sim.integrator.stages * springs
    for part in sim.parts.post_step:
        if isinstance(part, StrainLimit):  # its Jacobi iterations over the limited edges
            per_step += sim.system.substeps * part.iterations * len(part.pairs)
    return per_frame * per_step


@metric("cloth_cost", "evaluations", integer=True, default=False)
def cloth_cost(run: RunRecord) -> float:
    """Spring-term evaluations per frame of 1/30 s (the cloth assignment's cost, docs/assignments/README.md)."""
    return float(spring_evaluations_per_frame(run.sim, run.frames[-1][0]))


def show(name: str, value: float) -> str:
    """A metric's value as the manifest writes it: repr (reads back bit for bit), a count as a whole number."""
    value = float(value)
    found = known().get(name)
    if found is not None and found.integer and value.is_integer():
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

    every = known()
    for name in names:
        if name not in every:
            raise OptionError(("--metric",), f"unknown metric {name!r} (choose from: {', '.join(every)})")
    return list(dict.fromkeys(names))
