"""Aging: a per-particle pass after each step. age += h; a particle dies
(its slot's `alive` becomes 0) when its age reaches its lifespan, and an emitter's
slot goes back into that emitter's free set (emitters/emitter.py `release`)."""
import taichi as ti


@ti.data_oriented
class Aging:
    writes = ("age", "alive")

    def __init__(self, pools=()):
        self.pools = list(pools)
        """the emitters, whose slots are freed when their particles die"""

    def upload(self) -> None:
        pass

    @ti.func
    def after_step(self, state, i, x, v, h):
        age = state.age[i] + h
        state.age[i] = age
        if age >= state.get("lifespan", i):
            state.alive[i] = ti.cast(0, ti.i8)
            for pool in ti.static(self.pools):
                if pool.owns(i):
                    pool.release(i)
        return x, v
