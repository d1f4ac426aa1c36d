"""The simulation clock on the device, for passes and forces that depend on time
(emitters, turbulence): t0 and t1 [s] are the start and end of the current substep.

Time is a product, never a running sum: t0 = base + ticks·h, with `ticks` the
substeps taken (a 64-bit integer) and h the substep length (float64, whatever
the scene's precision), so with one substep per step t0 is exactly step·dt, the
time `Simulation.time` reports. Changing dt (`Simulation.set_dt`) folds the time
so far into `base`.
"""
import taichi as ti


@ti.data_oriented
class Clock:
    def __init__(self, arena):
        self.base = arena.scalar(ti.f64)
        """time [s] at tick 0 (moved on when dt changes)"""
        self.ticks = arena.scalar(ti.i64)
        """substeps since base"""
        self.t0 = arena.scalar(ti.f64)
        """start of the current substep [s]"""
        self.t1 = arena.scalar(ti.f64)
        """end of the current substep [s]"""

    @ti.func
    def begin(self, h: ti.f64):
        """At the start of a substep of length h [s]: set t0, t1."""
        self.t0[None] = self.base[None] + ti.cast(self.ticks[None], ti.f64) * h
        self.t1[None] = self.base[None] + ti.cast(self.ticks[None] + 1, ti.f64) * h

    @ti.func
    def end(self):
        """After the substep."""
        self.ticks[None] += 1

    @ti.func
    def now(self):
        """Time [s] at the start of the current substep (float64)."""
        return self.t0[None]

    def reset(self) -> None:
        self.base[None], self.ticks[None], self.t0[None], self.t1[None] = 0.0, 0, 0.0, 0.0

    def rebase(self, h: float) -> None:
        """Before the substep length changes from h [s]: keep the time reached so far."""
        self.base[None] = self.base[None] + self.ticks[None] * h
        self.ticks[None] = 0
