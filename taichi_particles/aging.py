"""Aging: a per-particle pass after each step. age += h; a particle dies
(its slot's `alive` becomes 0) when its age reaches its lifespan."""
import taichi as ti


@ti.data_oriented
class Aging:
    writes = ("age", "alive")

    def upload(self) -> None:
        pass

    @ti.func
    def after_step(self, state, i, x, v, h):
        age = state.age[i] + h
        state.age[i] = age
        if age >= state.get("lifespan", i):
            state.alive[i] = ti.cast(0, ti.i8)
        return x, v
