"""Aging: a per-particle pass after each step. A particle dies (its slot's `alive` becomes 0)
at the end of the first substep that ends at or after its death time `death` [s] (the
record's float64 birth time + lifespan: set at birth by emitters/emitter.py, the lifespan
itself for the particles alive at t = 0), and an emitter's slot goes back into that
emitter's free set (emitters/emitter.py `release`). The step reads that one number and
compares it with the clock (clock.py): nothing is written while a particle lives.

`age` is derived, lifespan − (death − t) [s] at the time t of the last substep's end, and
computed for every slot when a frame is taken (`looks`, as the emitters' over-life looks
are); a particle that never dies (lifespan inf) was born at t = 0, so its age is t.
The time left is subtracted from the lifespan, so a living particle's age stays below its
lifespan whatever the rounding (the time left, death − t > 0, rounds to a positive number)."""
import numpy as np
import taichi as ti

from ...registry import register_scene_part
from ..parts import Part, PartSpec

NEVER = 1e300
"""[s] a death time at or above this is never (lifespan inf): a finite bound, not an isinf
test, which fast math may assume away"""


@ti.func
def age_now(state, clock, i):
    """Particle i's age [s] at the end of the last substep (float64)."""
    death = state.get("death", i)
    age = clock.t1[None]
    if death < NEVER:
        age = ti.cast(state.get("lifespan", i), ti.f64) - (death - clock.t1[None])
    return age


@register_scene_part(30)
@ti.data_oriented
class Aging(Part):
    """Deaths at the lifespan (after each step) and the ages (when a frame is taken): a part
    of every scene with a finite lifespan or an emitter."""

    writes = ("age", "alive")
    uses_clock = True

    def __init__(self):
        self.pools = []
        """the parts that own pools of slots (emitters), whose slots are freed when their particles die"""

    @classmethod
    def from_scene(cls, model) -> list[PartSpec]:
        mortal = np.isfinite(model.initial["lifespan"]).any() or model.scene.emitters
        return [PartSpec(cls, where=("particles",))] if mortal else []

    @classmethod
    def make(cls, spec: PartSpec, making) -> "Aging":
        return cls()

    def link(self, parts: list) -> None:
        self.pools = [part for part in parts if part.is_pool]

    @ti.func
    def after_step(self, state, i, x, v, h):
        if self.clock.t1[None] >= state.get("death", i):
            state.alive[i] = ti.cast(0, ti.i8)
            for pool in ti.static(self.pools):
                if pool.owns(i):
                    pool.release(i)
        return x, v

    @ti.func
    def looks(self, state):
        """Every slot's age, when a frame is taken (a dead slot's too: the time since its last
        particle's birth, so it is the same whichever frames were taken)."""
        for i in range(state.n):
            state.age[i] = ti.cast(age_now(state, self.clock, i), state.real)
