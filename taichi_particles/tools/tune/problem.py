"""A tune's problem: the scene, the tuned params, the goals, and the sweep Task of one trial.

The scene is kept as its raw table (the file's keys, `--set` applied, file paths made absolute),
so a trial's scene is the raw table with the trial's values set on it: the same in this process,
a --jobs worker or a Ray worker on another machine (no scene file needed there). Paths that
`Simulation.set_param` takes for both ends of their range are tunable: their trials share one
compiled Simulation (sweep/worker.py); the others make a group of their own per value.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field

from ..sweep.grid import Axis, Combination, show
from ..sweep.worker import Task


@dataclass
class Problem:
    scene_name: str
    """the scene file (or "scene" for a Scene object), for messages"""
    raw: dict
    """the scene's table: the file's keys with --set applied"""
    params: list
    goals: list
    metrics: list
    """metrics measured per trial: the goals' first, then --metric's"""
    tunable: set = field(default_factory=set)
    steps: int | None = None
    every: int | None = None
    arch: str = "cpu"
    seed: int = 0
    tune_id: str = ""

    def overrides(self, values: dict) -> list[str]:
        """`PATH=VALUE` texts of the structural values (the scene file's keys a trial changes)."""
        return [f"{p.path}={show(values[p.path])}" for p in self.params if p.path not in self.tunable]

    def scene_table(self, values: dict) -> dict:
        """The raw scene table with `values` ({path: value}) written in (every path): best.toml."""
        from ...scene.loader import apply_override

        data = copy.deepcopy(self.raw)
        for p in self.params:
            apply_override(data, f"{p.path}={show(values[p.path])}")
        return data

    def task(self, number: int, values: dict, tile=None, renderer: str = "software") -> Task:
        """The sweep Task running trial `number` with `values` ({path: value})."""
        from ...scene.loader import apply_override
        from ...scene.schema import Scene, validated

        data = copy.deepcopy(self.raw)
        for assignment in self.overrides(values):
            apply_override(data, assignment)
        scene = validated(Scene, data).model_dump(exclude_none=True)
        group = tuple(self.overrides(values))  # trials with the same structural values share a Simulation
        runs = [(number, [(p.path, values[p.path]) for p in self.params if p.path in self.tunable])]
        return Task(self.tune_id, group, scene, runs, self.steps, self.every, self.metrics, tile, renderer, self.arch)

    def combination(self, number: int, values: dict) -> Combination:
        """The trial as a sweep Combination (for the manifest's row and the sheet's label)."""
        return Combination(number, {p.path: values[p.path] for p in self.params}, tuple(self.overrides(values)))


def ends(params) -> list[Combination]:
    """Two combinations: every param at its LO, every param at its HI (what validation tries)."""
    combos = []
    for k, side in enumerate(("lo", "hi")):
        values = {p.path: p.value(getattr(p, side)) for p in params}
        combos.append(Combination(k, values, tuple(f"{path}={show(v)}" for path, v in values.items())))
    return combos


def axes(params) -> list[Axis]:
    """The params as sweep Axes of their two ends (for sweep.runner.tunable_paths)."""
    return [Axis(p.path, (p.value(p.lo), p.value(p.hi)), (show(p.value(p.lo)), show(p.value(p.hi)))) for p in params]
