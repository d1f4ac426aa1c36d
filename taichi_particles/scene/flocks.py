"""`[[flock]]`: boids (Reynolds 1987) as ordinary particle slots, steered by the flock's rules.

A block puts `count` agents at random in `box` with random headings and speeds in `speed`
(from the scene's seed, on a stream of their own), and says how they steer (engine/flocks/):
`separation`, `alignment` and `cohesion`, each `{ weight, radius }` (weight 0 turns a rule off),
seen within `view_angle`; `avoid` steers around the colliders before contact, `goal` seeks a
point, `follow` seeks a particle (a leader), `walls` turn agents back inside a box, softly.
Periodic walls are the [simulation] box with `periodic` axes (positions wrap; every rule sees
its neighbours through the faces). `plane = "xz"` keeps agents on the ground (a crowd): y stays
at the box's lower y exactly.

Global particle indices: the flocks' slots come after the `[[particles]]` groups, the meshes
(cloths, ropes, soft bodies) and the fluids, each flock's `count` slots in file order, before the emitters' pools.
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..types import I32_MAX, Color, Int, Real, Vec3
from .strict import Strict

FLOCK_STREAM = 0xB01D5
"""the random stream of the flocks' positions and headings, apart from the seed's main one"""


class RuleSpec(Strict):
    weight: Real = Field(ge=0, description="how strongly the rule steers (0: off)")
    radius: Real = Field(gt=0, description="[m] neighbours closer than this take part")


class AvoidSpec(Strict):
    weight: Real = Field(default=3.0, ge=0, description="how strongly agents turn away from colliders (0: off)")
    distance: Real = Field(default=1.0, gt=0, description="[m] they start turning this far from a surface")


class GoalSpec(Strict):
    point: Vec3 = Field(description="[m] where the agents head")
    weight: Real = Field(default=0.5, ge=0, description="how strongly they seek it")


class FollowSpec(Strict):
    particle: Int = Field(ge=0, description="the global slot of the particle to follow (a leader)")
    weight: Real = Field(default=0.5, ge=0, description="how strongly they seek it")


class WallsSpec(Strict):
    lo: Vec3 = Field(description="[m] lower corner of the region agents are turned back into")
    hi: Vec3 = Field(description="[m] upper corner")
    margin: Real = Field(default=1.0, gt=0, description="[m] turning starts this far inside a wall, growing to full at it")
    weight: Real = Field(default=1.0, ge=0, description="how strongly they turn back")

    @model_validator(mode="after")
    def _ordered(self):
        for c in range(3):
            if not self.lo[c] < self.hi[c]:
                raise ValueError(f"lo must be below hi along {'xyz'[c]}, got {self.lo[c]:g} and {self.hi[c]:g}")
        return self


class FlockSpec(Strict):
    count: Int = Field(ge=1, le=I32_MAX, description="agents")
    box: tuple[Vec3, Vec3] = Field(description="[[lo], [hi]] corners [m] the agents start in (drawn from the seed)")
    speed: tuple[Real, Real] = Field(default=(1.0, 2.0), description="[min, max] start speed [m/s], random headings")
    separation: RuleSpec = Field(default_factory=lambda: RuleSpec(weight=3.0, radius=0.5),
                                 description="steer away from neighbours closer than radius")
    alignment: RuleSpec = Field(default_factory=lambda: RuleSpec(weight=1.0, radius=1.5),
                                description="steer towards the neighbours' mean heading")
    cohesion: RuleSpec = Field(default_factory=lambda: RuleSpec(weight=1.0, radius=1.5),
                               description="steer towards the neighbours' centre")
    view_angle: Real = Field(default=270.0, description="[degrees] in [0, 360]: neighbours outside this cone "
                                                        "around the heading are not seen")
    max_speed: Real = Field(default=3.0, gt=0, description="[m/s] agents never fly faster")
    min_speed: Real = Field(default=0.0, ge=0, description="[m/s] nor slower (birds keep flying)")
    max_force: Real = Field(default=10.0, gt=0, description="[N] the steering force's largest magnitude")
    response_time: Real = Field(default=0.5, gt=0, description="[s] τ: a rule asking for velocity u steers with "
                                                               "m (u − v) / τ")
    avoid: AvoidSpec = Field(default_factory=AvoidSpec, description="steering around colliders before contact")
    goal: GoalSpec | None = Field(default=None, description="{ point, weight }: a point to seek")
    follow: FollowSpec | None = Field(default=None, description="{ particle, weight }: a leader to seek")
    walls: WallsSpec | None = Field(default=None, description="{ lo, hi, margin, weight }: soft walls")
    plane: Literal["xz"] | None = Field(default=None, description='"xz": agents stay on the ground (y = box lo y)')
    mass: Real = Field(default=1.0, gt=0, description="[kg] per agent")
    radius: Real = Field(default=0.05, gt=0, description="[m] drawn size (a cone this long), and colliders keep "
                                                         "the centre this far from their surface")
    color: Color = Field(default=(0.95, 0.85, 0.55), description="RGB in [0, 1]")

    @model_validator(mode="after")
    def _consistent(self):
        if not 0.0 <= self.view_angle <= 360.0:
            raise ValueError(f"view_angle: {self.view_angle:g} degrees is outside [0, 360]")
        lo, hi = self.box
        for c in range(3):
            if lo[c] > hi[c]:
                raise ValueError(f"box: lo is above hi along {'xyz'[c]} ({lo[c]:g} > {hi[c]:g})")
        if not 0 <= self.speed[0] <= self.speed[1]:
            raise ValueError(f"speed: [min, max] needs 0 <= min <= max, got {list(self.speed)}")
        if self.min_speed > self.max_speed:
            raise ValueError(f"min_speed: {self.min_speed:g} m/s is above max_speed = {self.max_speed:g} m/s")
        if self.speed[1] > self.max_speed:
            raise ValueError(f"speed: agents would start at up to {self.speed[1]:g} m/s, above max_speed = "
                             f"{self.max_speed:g} m/s")
        return self

    @property
    def widest_rule(self) -> str | None:
        """The name of the rule that is on with the largest radius (None: every rule is off)."""
        on = [name for name in ("separation", "alignment", "cohesion") if getattr(self, name).weight > 0]
        return max(on, key=lambda name: getattr(self, name).radius, default=None)

    @property
    def reach(self) -> float:
        """[m] the largest radius of a rule that is on: the neighbour search's reach for this flock (0: none)."""
        rule = self.widest_rule
        return 0.0 if rule is None else getattr(self, rule).radius


def flock_offsets(scene) -> list[int]:
    """The global index of each flock's first slot (after the groups, the meshes and the fluids), and one past
    the last flock's last slot (where the emitters' pools start): len(scene.flock) + 1 numbers."""
    from .fluids import fluid_offsets

    first = fluid_offsets(scene)[-1]
    offsets = [first]
    for spec in scene.flock:
        first += spec.count
        offsets.append(first)
    return offsets


def flock_state(spec: FlockSpec, seed: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Flock k's start: positions x (count, 3) uniform in its box and velocities v (count, 3) with
    uniform random headings (on the sphere; on the ground's circle with plane = "xz") and speeds
    uniform in `speed` [m/s], from (seed, FLOCK_STREAM, k)."""
    rng = np.random.default_rng([seed, FLOCK_STREAM, k])
    n = spec.count
    lo, hi = np.asarray(spec.box, dtype=np.float64)
    x = lo + (hi - lo) * rng.random((n, 3))
    heading = rng.normal(size=(n, 3))
    if spec.plane == "xz":
        x[:, 1] = lo[1]
        heading[:, 1] = 0.0
    norms = np.linalg.norm(heading, axis=1, keepdims=True)
    heading = np.where(norms > 0, heading / np.where(norms > 0, norms, 1.0), np.array([1.0, 0.0, 0.0]))
    speed = spec.speed[0] + (spec.speed[1] - spec.speed[0]) * rng.random((n, 1))
    return x, heading * speed


def cos_half_view(view_angle: float) -> float:
    """cos(view_angle / 2): a neighbour at direction u from an agent heading h is seen when h · u ≥ this."""
    return math.cos(math.radians(view_angle) / 2) if view_angle < 360 else -2.0
