"""The search space: `--param PATH=LO:HI[:int][:log]` options, as Optuna distributions.

    --param emitters.0.speed=1:20            a float in [1, 20] m/s
    --param simulation.substeps=2:12:int     an integer in [2, 12]
    --param cloth.0.stretch.ks=100:5000:log  a float, sampled uniformly in log(ks)

Paths are scene keys, as for `--set` and a sweep's `--grid`; both ends of every range are applied to
the scene and validated before any trial runs (a bad path or value: one line naming --param).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ...errors import OptionError
from ..sweep.grid import each_once

FLAGS = ("int", "log")


@dataclass(frozen=True)
class Param:
    """One tuned path and its range [lo, hi] (integer: whole numbers; log: uniform in log)."""

    path: str
    lo: float
    hi: float
    integer: bool = False
    log: bool = False

    def distribution(self):
        """The Optuna distribution of this range."""
        from optuna.distributions import FloatDistribution, IntDistribution

        if self.integer:
            return IntDistribution(int(self.lo), int(self.hi), log=self.log)
        return FloatDistribution(self.lo, self.hi, log=self.log)

    def value(self, x):
        """A sampled value as the scene takes it (int for an integer range)."""
        return int(x) if self.integer else float(x)


def parse_number(text: str, where: tuple, what: str, integer: bool) -> float:
    try:
        value = int(text) if integer else float(text)
    except ValueError:
        kind = "a whole number" if integer else "a number"
        raise OptionError(where, f"{what} must be {kind}, got {text!r}") from None
    if not math.isfinite(value):
        raise OptionError(where, f"{what} must be finite, got {text!r}")
    return value


def parse_param(option: str) -> Param:
    """One `--param PATH=LO:HI[:int][:log]`; a malformed one is an OptionError naming it."""
    path, _, text = (s.strip() for s in option.partition("="))
    where = (f"--param {path}",)
    if not _ or ":" not in text:
        raise OptionError(where, "expected PATH=LO:HI (add :int or :log), e.g. --param emitters.0.rate=500:5000")
    if not path or "" in path.split("."):
        raise OptionError(where, f"empty key in the path {path!r}")
    lo_text, hi_text, *flags = (s.strip() for s in text.split(":"))
    unknown = [f for f in flags if f not in FLAGS]
    if unknown or len(set(flags)) != len(flags):
        raise OptionError(where, f"unknown or repeated flag {':'.join(flags)!r} (flags: :int, :log)")
    integer, log = "int" in flags, "log" in flags
    lo = parse_number(lo_text, where, "LO", integer)
    hi = parse_number(hi_text, where, "HI", integer)
    if lo >= hi:
        raise OptionError(where, f"LO must be below HI, got {lo_text}:{hi_text}")
    if log and lo <= 0:
        raise OptionError(where, f"a :log range must be above 0, got LO = {lo_text}")
    return Param(path, lo, hi, integer, log)


def parse_space(options: list[str]) -> list[Param]:
    """The params of the `--param` options, each path once, at least one."""
    if not options:
        raise OptionError(("--param",), "give at least one --param PATH=LO:HI")
    params = [parse_param(o) for o in options]
    each_once([p.path for p in params], "--param")
    return params
