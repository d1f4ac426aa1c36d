"""What a tune aims at: `--goal` options, each a metric of the sweep (metrics.py) and a target.

    --goal peak_height=2          hit 2: error |m − T| / |T| (|m − T| when T = 0)
    --goal peak_height=2m         the same, the unit checked against the metric's (m)
    --goal mean_alive=2000@2      weight 2 in the weighted sum (default 1)
    --goal lowest>=-0.15m         a limit: error max(0, L − m) / |L| (0 once met)
    --goal cloth_cost<=8000       a limit: error max(0, m − L) / |L|

The objective is Σ_g weight_g · error_g (minimised); with --pareto each goal's error is an
objective of its own (Optuna's multi-objective TPE) and the weighted sum only picks best.toml.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ...errors import OptionError

GOAL = re.compile(r"^\s*(?P<metric>[A-Za-z_]\w*)\s*(?P<op><=|>=|=)\s*(?P<target>[^@]*?)\s*(@\s*(?P<weight>.*?))?\s*$")
NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
UNIT_WORDS = {"particles": ("particles", "count")}
"""other spellings a target's unit may use for a metric's unit"""


@dataclass(frozen=True)
class Goal:
    """A metric, how it is compared ("=", "<=", ">="), its target [the metric's unit] and weight."""

    metric: str
    op: str
    target: float
    weight: float = 1.0

    def error(self, value: float) -> float:
        """How far `value` is from the goal, relative to |target| (absolute when the target is 0)."""
        scale = abs(self.target) or 1.0
        if self.op == "=":
            miss = abs(value - self.target)
        elif self.op == "<=":
            miss = max(0.0, value - self.target)
        else:
            miss = max(0.0, self.target - value)
        return miss / scale

    def text(self) -> str:
        return f"{self.metric}{self.op}{self.target:g}" + (f"@{self.weight:g}" if self.weight != 1 else "")


def parse_goal(option: str) -> Goal:
    """One `--goal METRIC=TARGET[UNIT][@WEIGHT]` (or <=, >=); an OptionError naming it when bad."""
    from ..sweep.metrics import known

    measures = known()
    match = GOAL.match(option)
    if match is None:
        raise OptionError(("--goal",), f"expected METRIC=TARGET (or <=, >=), e.g. --goal peak_height=2m, got {option!r}")
    name, op, target = match["metric"], match["op"], match["target"]
    where = (f"--goal {name}",)
    if name not in measures:
        raise OptionError(where, f"unknown metric {name!r} (choose from: {', '.join(measures)})")
    number = NUMBER.match(target)
    if number is None:
        raise OptionError(where, f"the target must be a number (with the unit {measures[name].unit} or none), got {target!r}")
    unit = target[number.end():].strip()
    wanted = measures[name].unit
    if unit and unit not in UNIT_WORDS.get(wanted, (wanted,)):
        raise OptionError(where, f"{name} is in {wanted}, the target {target!r} is in {unit!r}")
    weight = 1.0
    if match["weight"] is not None:
        try:
            weight = float(match["weight"])
        except ValueError:
            weight = float("nan")
        if not (math.isfinite(weight) and weight > 0):
            raise OptionError(where, f"the weight after @ must be a number > 0, got {match['weight']!r}")
    value = float(number.group())
    if not math.isfinite(value):
        raise OptionError(where, f"the target must be finite, got {target!r}")
    return Goal(name, op, value, weight)


def parse_goals(options: list[str]) -> list[Goal]:
    """The goals of the `--goal` options, at least one, each metric and comparison once."""
    if not options:
        raise OptionError(("--goal",), "give at least one --goal METRIC=TARGET")
    goals = [parse_goal(o) for o in options]
    keys = [(g.metric, g.op) for g in goals]
    for goal, key in zip(goals, keys):
        if keys.count(key) > 1:
            raise OptionError((f"--goal {goal.metric}",), f"is given twice with {goal.op}")
    return goals


def errors(goals: list[Goal], metrics: dict) -> list[float]:
    """Each goal's error for a run's metrics ({name: value}); a metric that is not a number
    (nothing alive to measure) raises ValueError naming it."""
    out = []
    for goal in goals:
        value = float(metrics[goal.metric])
        if not math.isfinite(value):
            raise ValueError(f"{goal.metric} is {value} (nothing to measure)")
        out.append(goal.error(value))
    return out


def weighted_sum(goals: list[Goal], errs: list[float]) -> float:
    """Σ_g weight_g · error_g: the single objective (and best.toml's pick on a Pareto front)."""
    return float(sum(g.weight * e for g, e in zip(goals, errs)))
