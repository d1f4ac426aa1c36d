"""Boids (Reynolds 1987, "Flocks, herds and schools"): each agent steers by what it sees nearby.

An agent i at x with velocity v and mass m sees its neighbours j within a rule's radius r_k
and inside its view cone (the angle between v and x_j − x is at most view_angle / 2; separation
feels every neighbour, seen or not); with
d_ij = x_i − x_j (the nearest image in a periodic box), F_max = max_force, τ = response_time:

    separation   F_s = w_s F_max Σ_j (1 − |d_ij| / r_s) d̂_ij     a repulsion, strongest at contact
    cohesion     F_c = w_c F_max c̄ / r_c,  c̄ = (1/n) Σ_j (x_j − x_i)   a spring to their centre

each capped at F_max. The others steer towards a desired velocity u of speed max_speed,
F = w limit(m (u − v) / τ, F_max):

    alignment    u ∥ Σ_j v_j              the neighbours' mean heading
    avoid        u ∥ (1 − s) t̂ + s N     along a collider's surface and away from it, s = 1 − gap / distance,
                                          when it is closer than `avoid.distance` and closing in
    goal/follow  u ∥ p − x_i              towards a point, or a leader's position

(alignment and cohesion count the agent's own flock only).

Soft walls push inside with w m max_speed / τ times the depth into their margin / margin.
As in Reynolds' prioritised acceleration, not hitting anything comes first: separation,
avoidance and walls take up to F_max, and the rest (alignment, cohesion, goals) gets what
they leave, F = limit(F_s + F_avoid + F_walls, F_max) + limit(F_a + F_c + F_goal, F_max − |…|).
F is added into the force accumulator, so any integrator moves the agents and any other
force (wind, gravity) acts too. After each step an agent's speed is kept in [min_speed,
max_speed]; with plane = "xz" its height and vertical velocity are reset to the ground's (exactly).

Separation counts every particle near an agent (another flock's too: crowds avoid each
other); alignment and cohesion count the agent's own flock. The neighbours come from the
shared grid (neighbours.py), one fold per agent over its list: no atomics, the same sums in
the same order on every run.
"""
import math

import numpy as np
import taichi as ti

from ...registry import register_scene_part
from ...scene.flocks import cos_half_view, flock_offsets
from ..frozen import Frozen
from ..neighbours import NeighbourGrid
from ..params import ParamsModel
from ..parts import PartSpec
from ..forces.base import NaryForce

SEPARATION, ALIGNMENT, ALIGNED, COHESION, COHERED = 0, 3, 6, 7, 10
"""where each sum sits in the 11-vector a neighbour fold accumulates: Σ d/|d|² (3), Σ v_j (3),
their count, Σ (x_j − x_i) (3), their count"""


@register_scene_part(25)
@ti.data_oriented
class Flock(NaryForce):
    """One [[flock]] block's agents, slots offset … offset + count − 1 (module docstring)."""

    type_name = "flock"

    @classmethod
    def from_scene(cls, model) -> list[PartSpec]:
        offsets = flock_offsets(model.scene)
        return [PartSpec(cls, spec, {"offset": offsets[k]}, ("flock", k)) for k, spec in enumerate(model.scene.flock)]

    @classmethod
    def make(cls, spec: PartSpec, making) -> "Flock":
        return cls(spec.params, making.real, making.arena, spec.data["offset"])

    def __init__(self, spec, real, arena, offset: int):
        super().__init__(ParamsModel(), real, arena)
        self.spec, self.offset, self.end = spec, int(offset), int(offset) + spec.count
        self.rules = {name: getattr(spec, name) for name in ("separation", "alignment", "cohesion")}
        self.on = {name: rule.weight > 0 for name, rule in self.rules.items()}
        """which neighbour rules are compiled in"""
        self.cos_half = cos_half_view(spec.view_angle)
        self.has = {"goal": spec.goal is not None, "follow": spec.follow is not None, "walls": spec.walls is not None}
        """which optional terms are compiled in (decided here: `is None` cannot be asked in a kernel)"""
        c = lambda value: Frozen(value, real)  # noqa: E731  (a constant of the scene's precision)
        self.radius2 = {name: c(rule.radius ** 2) for name, rule in self.rules.items()}
        self.weight = {name: c(rule.weight) for name, rule in self.rules.items()}
        self.view2 = c(self.cos_half**2)
        self.per_separation = c(1.0 / spec.separation.radius)
        self.per_cohesion = c(1.0 / spec.cohesion.radius)
        self.max_speed, self.min_speed, self.max_force = c(spec.max_speed), c(spec.min_speed), c(spec.max_force)
        self.rate = c(1.0 / spec.response_time)
        """1/τ [1/s]"""
        self.avoid_weight, self.avoid_distance = c(spec.avoid.weight), c(spec.avoid.distance)
        if spec.goal is not None:
            self.goal_point, self.goal_weight = c(spec.goal.point), c(spec.goal.weight)
        if spec.follow is not None:
            self.leader, self.follow_weight = int(spec.follow.particle), c(spec.follow.weight)
        if spec.walls is not None:
            self.wall_lo, self.wall_hi = c(spec.walls.lo), c(spec.walls.hi)
            self.per_margin, self.wall_weight = c(1.0 / spec.walls.margin), c(spec.walls.weight)
        self.ground = c(spec.box[0][1])
        """[m] the height agents keep with plane = "xz" (the box's lower y)"""
        self.grid = None
        self.pair_count = spec.count * 16

    def link(self, parts: list) -> None:
        self.grid = next((p for p in parts if isinstance(p, NeighbourGrid)), None)
        self.has["grid"] = self.grid is not None
        self.looks_around = self.has["grid"] and any(self.on.values())
        """whether the neighbour rules are compiled in"""
        self.obstacles = [p for p in parts if p.kind == "collider" and hasattr(p, "nearest")]
        """the colliders agents steer around (those with a signed distance, collisions/base.py)"""
        if self.grid is not None and not self.grid.all_pairs:
            self.pair_count = self.spec.count * self.grid.capacity

    # -- the rules -----------------------------------------------------------------------------
    @ti.func
    def seen(self, acc, i, j, d, r2):
        """acc plus neighbour j's share of the sums (SEPARATION …): separation from every
        neighbour (one need not see a neighbour to keep from hitting it), the others if agent i sees it."""
        if ti.static(self.on["separation"]):
            if r2 > 0 and r2 < self.radius2["separation"][None]:
                push = d * (1 / ti.sqrt(r2) - self.per_separation[None])  # d̂ (1 − r / r_s)
                for c in ti.static(range(3)):
                    acc[SEPARATION + c] += push[c]
        vi = self.state.v[i]
        visible = r2 > 0
        if ti.static(self.cos_half > -1.0):  # inside the view cone: a = −d · v ≥ c |d| |v|, c = cos(angle/2),
            a = -d.dot(vi)  # squared to spare a square root per pair: b = c² |d|² |v|²
            b = self.view2[None] * r2 * vi.dot(vi)
            if ti.static(self.cos_half >= 0):
                visible = visible and a >= 0 and a * a >= b
            else:
                visible = visible and (a >= 0 or a * a <= b)
        if visible:
            same = j >= self.offset and j < self.end
            if ti.static(self.on["alignment"]):
                if same and r2 < self.radius2["alignment"][None]:
                    vj = self.state.v[j]
                    for c in ti.static(range(3)):
                        acc[ALIGNMENT + c] += vj[c]
                    acc[ALIGNED] += 1
            if ti.static(self.on["cohesion"]):
                if same and r2 < self.radius2["cohesion"][None]:
                    for c in ti.static(range(3)):
                        acc[COHESION + c] -= d[c]
                    acc[COHERED] += 1
        return acc

    @ti.func
    def limited(self, f, cap):
        """f with its magnitude capped at cap [N]."""
        size = f.norm()
        if size > cap:
            f *= cap / size
        return f

    @ti.func
    def toward(self, direction, v, m):
        """The steering force [N] of a rule that wants to fly along `direction` at max_speed:
        limit(m (u − v) / τ); nothing when direction is 0."""
        f = ti.Vector.zero(self.real, 3)
        size = direction.norm()
        if size > 0:
            u = direction * (self.max_speed[None] / size)
            f = self.limited((u - v) * (m * self.rate[None]), self.max_force[None])
        return f

    @ti.func
    def steering(self, state, i):
        """Agent i's steering force [N] (module docstring)."""
        x, v, m = state.x[i], state.v[i], state.get("mass", i)
        cap = self.max_force[None]
        urgent = ti.Vector.zero(self.real, 3)  # first call on max_force: not to hit anything
        f = ti.Vector.zero(self.real, 3)  # what is left goes to flying together and to the goals
        if ti.static(self.looks_around):
            s = self.grid.sum_pairs(self.seen, state, i, ti.Vector.zero(self.real, 11))
            if ti.static(self.on["separation"]):
                away = ti.Vector([s[SEPARATION], s[SEPARATION + 1], s[SEPARATION + 2]])
                urgent += self.limited(away * (self.weight["separation"][None] * cap), cap)
            if ti.static(self.on["alignment"]):
                heading = ti.Vector([s[ALIGNMENT], s[ALIGNMENT + 1], s[ALIGNMENT + 2]])  # their mean heading
                f += self.weight["alignment"][None] * self.toward(heading, v, m)
            if ti.static(self.on["cohesion"]):
                if s[COHERED] > 0:  # a spring to their centre, full strength at the radius
                    centre = ti.Vector([s[COHESION], s[COHESION + 1], s[COHESION + 2]]) / s[COHERED]
                    f += self.limited(centre * (self.weight["cohesion"][None] * cap * self.per_cohesion[None]), cap)
        if ti.static(self.spec.avoid.weight > 0):
            for k in ti.static(range(len(self.obstacles))):
                urgent += self.avoid_weight[None] * self.around(self.obstacles[k], i, x, v, m)
        if ti.static(self.has["walls"]):
            urgent += self.wall_weight[None] * self.inward(x) * (m * self.max_speed[None] * self.rate[None])
        if ti.static(self.has["goal"]):
            f += self.goal_weight[None] * self.toward(self.goal_point[None] - x, v, m)
        if ti.static(self.has["follow"]):
            ahead = state.x[self.leader] - x
            if ti.static(self.has["grid"]):
                ahead = -self.grid.image(x - state.x[self.leader])
            f += self.follow_weight[None] * self.toward(ahead, v, m)
        urgent = self.limited(urgent, cap)
        return urgent + self.limited(f, cap - urgent.norm())

    @ti.func
    def around(self, collider: ti.template(), i, x, v, m):
        """The steering force [N] that turns agent i along collider's surface and away from it
        when it is within `avoid.distance` of it and closing in (before contact)."""
        big_d, n = collider.nearest(i, x)
        gap = big_d - self.state.get("radius", i)
        f = ti.Vector.zero(self.real, 3)
        closing = n.dot(v)
        if gap < self.avoid_distance[None] and closing < 0:
            s = ti.min(ti.max(1 - gap / self.avoid_distance[None], 0.0), 1.0)
            along = v - closing * n
            size = along.norm()
            t = n
            if size > 0:
                t = along / size
            f = self.toward((1 - s) * t + s * n, v, m)
        return f

    @ti.func
    def inward(self, x):
        """Soft walls: per axis, the depth into the margin inside lo or hi over the margin (0 … 1), signed inwards."""
        push = ti.Vector.zero(self.real, 3)
        for c in ti.static(range(3)):
            low = (self.wall_lo[None][c] - x[c]) * self.per_margin[None] + 1
            high = (x[c] - self.wall_hi[None][c]) * self.per_margin[None] + 1
            push[c] = ti.min(ti.max(low, 0.0), 1.0) - ti.min(ti.max(high, 0.0), 1.0)
        return push

    @ti.func
    def accumulate(self, state):
        for i in range(self.offset, self.end):
            if state.is_alive(i):
                state.f[i] += self.steering(state, i)

    # -- after each step: speed limits and the ground ------------------------------------------
    @ti.func
    def after_step(self, state, i, x, v, h):
        if i >= self.offset and i < self.end:
            if ti.static(self.spec.plane == "xz"):
                x[1] = self.ground[None]
                v[1] = 0.0
            speed = v.norm()
            if speed > self.max_speed[None]:
                v *= self.max_speed[None] / speed
            elif ti.static(self.spec.min_speed > 0):
                if speed > 0 and speed < self.min_speed[None]:
                    v *= self.min_speed[None] / speed
        return x, v


def order_parameter(v) -> float:
    """φ = |Σ v| / Σ |v| of velocities v (n, 3): 1 when every agent flies the same way, ~1/√n at random."""
    v = np.asarray(v, dtype=np.float64)
    total = np.linalg.norm(v, axis=1).sum()
    return float(np.linalg.norm(v.sum(axis=0)) / total) if total > 0 else math.nan
