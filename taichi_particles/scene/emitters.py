"""`[[emitters]]`: particle sources with a pool of `capacity` slots (see emitters/).

Every number here is a live tunable (`--set emitters.0.rate=500`,
`Simulation.set_param`, the window's sliders); what sets the compiled shape of
the pass (capacity, overflow, the shape's type, how many bursts, keyframes or
curve stops, blend, which colliders have rules, whether temperatures are used)
is fixed for a Simulation.

Start values are a constant or a uniform range `[lo, hi]` (colours: one RGB or
`[[r, g, b], [r, g, b]]`, mixed by one random number). Over-life curves are
stops `[[t, r, g, b], ...]` / `[[t, s], ...]` with t = age / lifespan in [0, 1],
interpolated linearly and held at the ends.

Global particle indices: the emitters' slots come after the `[[particles]]`
groups, the meshes and the flocks, each emitter's `capacity` slots in file order.
"""
from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import AfterValidator, BeforeValidator, Discriminator, Field, Tag, model_validator

from ..registry import EMITTER_SHAPES
from ..types import I32_MAX, Color, Int, NonNegative, Real, Vec3, check_number, norm
from .effects import PRESETS
from .strict import Strict


def _range_of(item_is_vector: bool):
    def check(value):
        if isinstance(value, (list, tuple)) and (len(value) == 2 and (not item_is_vector or isinstance(value[0], (list, tuple)))):
            return tuple(value)
        return value
    return check


def _range(item, lo=None, hi=None, vector=False):
    """A constant `item` or a uniform range [lo, hi] of them (lo ≤ hi)."""
    def ordered(value):
        if isinstance(value, tuple) and len(value) == 2:
            a, b = value
            if (not vector and a > b):
                raise ValueError(f"a range [lo, hi] needs lo <= hi, got {list(value)}")
        return value
    one = Annotated[item, Field(ge=lo, le=hi)] if (lo is not None or hi is not None) else item
    return Annotated[Union[Annotated[one, Tag("one")], Annotated[tuple[one, one], Tag("range")]],
                     Discriminator(lambda v: "range" if isinstance(v, (list, tuple)) and len(v) == 2 and
                                   (not vector or isinstance(v[0], (list, tuple))) else "one"),
                     BeforeValidator(_range_of(vector)), AfterValidator(ordered)]


Range = _range(Real)
PositiveRange = _range(Annotated[Real, Field(gt=0)])
NonNegativeRange = _range(NonNegative)
AngleRange = _range(Annotated[Real, Field(ge=0, le=180)])
ColorRange = _range(Color, vector=True)


def as_range(value) -> tuple:
    """(lo, hi) of a validated start value: a constant c gives (c, c); a range is already a pair
    (a colour is a 3-tuple, so a pair is always a range)."""
    return value if isinstance(value, tuple) and len(value) == 2 else (value, value)


def _stops(width: int, what: str):
    """A validator for one stop (or keyframe) row: [t, and `width` numbers]."""
    def check(row):
        if not isinstance(row, (list, tuple)) or len(row) != width + 1:
            raise ValueError(f"expected [t, {what}], got {row!r}")
        for c in row:
            check_number(c)
        return [float(c) for c in row]
    return check


MAX_RATE = 1e9
"""particles per second; more is surely a typo (and rate·t must stay far inside a 64-bit count)"""


class ShapeParams(Strict):
    """An emitter's `shape = { type = "NAME", ... }`: the keys of the registered shape NAME
    (registry.EMITTER_SHAPES, filled by engine/emitters/shapes/, one file per shape). Validating
    this base picks the registered shape's own `Params` model by `type` (default "point")."""

    type: str = Field(default="point", description="the shape's name: point | sphere | disk | box | cone, or a registered one")

    @model_validator(mode="wrap")
    @classmethod
    def _registered_shape(cls, data, handler):
        if cls is not ShapeParams or isinstance(data, ShapeParams):
            return handler(data)
        if not isinstance(data, dict):
            raise ValueError(f"must be a table {{ type = \"NAME\", ... }}, got {data!r}")
        kind = data.get("type", "point")
        shape = EMITTER_SHAPES.get(kind) if isinstance(kind, str) else None
        if shape is None:
            raise ValueError(f"type: unknown emitter shape {kind!r} (known: {', '.join(sorted(EMITTER_SHAPES))})")
        keys = shape.Params.model_fields
        unknown = [key for key in data if key not in keys]
        if unknown:  # named here: the error's location alone would list the base's keys
            raise ValueError(f"unknown key {unknown[0]!r} for a {kind} (valid keys: {', '.join(sorted(keys))})")
        return shape.Params.model_validate(data)


def _point() -> ShapeParams:
    return ShapeParams.model_validate({"type": "point"})


class Burst(Strict):
    time: NonNegative = Field(description="[s] of the first burst")
    count: Int = Field(ge=1, le=I32_MAX, description="particles per burst")
    cycles: Int = Field(default=1, ge=1, le=I32_MAX, description="number of bursts")
    interval: Real = Field(default=1.0, gt=0, description="[s] between bursts")


class CollisionRule(Strict):
    collider: Int | None = Field(default=None, ge=0, description="index in [[colliders]]; omitted: every collider")
    kill_after: Int = Field(default=0, ge=0, le=100, description="the particle dies on this hit (1: on the first); 0: never")
    life_loss: Real = Field(default=0.0, ge=0, lt=1, description="each hit multiplies the lifespan by (1 − life_loss)")


class EmitterSpec(Strict):
    """One `[[emitters]]` entry (see the module docstring and docs/guide/emitters.md)."""

    effect: Literal["fire", "smoke", "sparks"] | None = Field(default=None, description="a preset: defaults for keys not given")
    capacity: Int = Field(ge=1, le=I32_MAX, description="slots in the pool")
    overflow: Literal["drop_new", "kill_oldest", "error"] = Field(
        default="drop_new", description="a full pool drops the birth, kills the particle at the kill cursor, or stops the run")
    rate: NonNegative = Field(default=0.0, le=MAX_RATE, description="[particles/s], at most 1e9")
    bursts: list[Burst] = Field(default_factory=list, description="bursts of `count` particles at given times")
    start: NonNegative = Field(default=0.0, description="[s] emission (rate) begins")
    stop: Real | None = Field(default=None, description="[s] emission (rate) ends; default never")
    position: Vec3 = Field(default=(0.0, 0.0, 0.0), description="[m] the emitter at t = 0")
    direction: Vec3 = Field(default=(0.0, 1.0, 0.0), description="orientation of the shape and centre of the spread cone")
    velocity: Vec3 = Field(default=(0.0, 0.0, 0.0), description="[m/s] the emitter moves: position + velocity·t")
    keyframes: list[Annotated[list, BeforeValidator(_stops(3, "x, y, z"))]] = Field(
        default_factory=list, description="[[t, x, y, z], ...]: the path of the emitter (instead of velocity)")
    shape: ShapeParams = Field(default_factory=_point,
                         description="where particles start: { type = point | sphere | disk | box | cone, ... }")
    lifespan: PositiveRange = Field(default=1.0, description="[s]")
    speed: NonNegativeRange = Field(default=1.0, description="[m/s]")
    spread: AngleRange = Field(default=0.0, description="cone half-angle about direction [degrees]")
    size: PositiveRange = Field(default=0.02, description="radius [m]")
    color: ColorRange = Field(default=(1.0, 1.0, 1.0),
                              description="RGB in [0, 1], or a range [[r, g, b], [r, g, b]] mixed by one random number")
    mass: PositiveRange = Field(default=1.0, description="[kg]")
    fluid: Int | None = Field(default=None, ge=0, description="the [[fluid]] (its index) whose particles it emits: "
                                                             "they take the fluid's mass and radius (mass and size "
                                                             "are not used) and its solver (pouring)")
    inherit_velocity: Real = Field(default=0.0, description="share of the emitter's velocity the particles get")
    temperature: NonNegativeRange | None = Field(default=None, description="[K] at birth (fire, smoke); buoyancy reads it")
    cooling: NonNegative = Field(default=0.0, description="[1/s]: T(age) = T0 exp(−cooling · age)")
    color_over_life: list[Annotated[list, BeforeValidator(_stops(3, "r, g, b"))]] | None = Field(
        default=None, description="[[t, r, g, b], ...], t = age / lifespan: colour over life (piecewise linear)")
    size_over_life: list[Annotated[list, BeforeValidator(_stops(1, "scale"))]] | None = Field(
        default=None, description="[[t, scale], ...]: radius = size × scale over life")
    opacity_over_life: list[Annotated[list, BeforeValidator(_stops(1, "opacity"))]] | None = Field(
        default=None, description="[[t, a], ...]: opacity × a over life")
    color_over_temperature: list[Annotated[list, BeforeValidator(_stops(3, "r, g, b"))]] | None = Field(
        default=None, description="[[T, r, g, b], ...]: colour from temperature [K] (fire's blackbody ramp)")
    opacity: Real = Field(default=1.0, ge=0, le=1, description="start opacity (alpha) or intensity (additive)")
    blend: Literal["opaque", "alpha", "additive"] = Field(
        default="opaque", description="drawn as lit balls, alpha-composited (smoke) or added (fire, sparks)")
    streak: NonNegative = Field(default=0.0, description="[s]: draw each particle as a streak from x − v·streak to x")
    on_collision: list[CollisionRule] = Field(default_factory=list, description="what a hit does: count, shorten the life, kill")
    seed: Int = Field(default=0, ge=0, le=2**32 - 1, description="added to simulation.seed for this emitter's draws")

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data):
        if isinstance(data, dict) and data.get("effect") in PRESETS:
            preset = dict(PRESETS[data["effect"]])
            if "color_over_life" in data:  # the user's colour curve replaces the preset's temperature ramp
                preset.pop("color_over_temperature", None)
            return {**preset, **data}
        return data

    @model_validator(mode="after")
    def _consistent(self):
        if norm(self.direction) < 1e-12:
            raise ValueError("direction: must not be zero")
        if self.stop is not None and self.stop <= self.start:
            raise ValueError(f"stop: must be after start ({self.start:g} s), got {self.stop:g}")
        if self.keyframes and any(self.velocity):
            raise ValueError("velocity: give velocity or keyframes, not both")
        times = [k[0] for k in self.keyframes]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError("keyframes: times must increase")
        for name in ("color_over_life", "size_over_life", "opacity_over_life", "color_over_temperature"):
            stops = getattr(self, name)
            if stops is None:
                continue
            if not stops:
                raise ValueError(f"{name}: give at least one stop")
            t = [row[0] for row in stops]
            if any(b <= a for a, b in zip(t, t[1:])):
                raise ValueError(f"{name}: stop positions must increase, got {t}")
            if name != "color_over_temperature" and not all(0 <= x <= 1 for x in t):
                raise ValueError(f"{name}: stop positions are age / lifespan, in [0, 1]; got {t}")
            values = [c for row in stops for c in row[1:]]
            if name != "size_over_life" and not all(0 <= c <= 1 for c in values):
                raise ValueError(f"{name}: values must be in [0, 1]")
            if name == "size_over_life" and min(values) < 0:
                raise ValueError(f"{name}: scales must be >= 0")
        if self.color_over_life is not None and self.color_over_temperature is not None:
            raise ValueError("color_over_temperature: give color_over_life or color_over_temperature, not both")
        if self.color_over_temperature is not None and self.temperature is None:
            raise ValueError("color_over_temperature: needs temperature")
        first = {}
        for r, rule in enumerate(self.on_collision):  # one rule per collider: a second would be dropped
            if rule.collider in first:
                which = "every collider (no collider key)" if rule.collider is None else f"collider {rule.collider}"
                raise ValueError(f"on_collision: rules {first[rule.collider]} and {r} are both for {which}; "
                                 "give one rule per collider")
            first[rule.collider] = r
        if self.blend == "opaque" and (self.opacity < 1 or self.opacity_over_life is not None):
            raise ValueError('blend: opacity needs blend = "alpha" or "additive" (opaque particles are solid)')
        return self

    @property
    def stop_time(self) -> float:
        return math.inf if self.stop is None else self.stop


def emitter_offsets(scene) -> list[int]:
    """The global index of each emitter's first slot (after the groups, the meshes and the flocks)."""
    from .flocks import flock_offsets

    first = flock_offsets(scene)[-1]
    offsets = []
    for spec in scene.emitters:
        offsets.append(first)
        first += spec.capacity
    return offsets


def fluid_pools(scene, k: int) -> list[tuple[int, int]]:
    """(first slot, capacity) of each emitter's pool that pours into fluid k (`[[emitters]] fluid = k`)."""
    return [(offset, e.capacity) for e, offset in zip(scene.emitters, emitter_offsets(scene)) if e.fluid == k]
