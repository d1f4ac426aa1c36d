"""A bank of K independent oscillators ẍ = −s_j² x in one Simulation, for the integrator's
one-step map and stability runs at K values of ωh at once.

Particle 0 is a pinned anchor at the origin; particles 1..2K sit at x = (1, 0, 0) with
v = 0 (the "a" copies, odd indices) or v = (1, 0, 0) (the "b" copies), each on a zero-rest-length
spring of stiffness k = s_j² [N/m] to the anchor, mass 1 kg, step h = 1 s, so ωh = s_j.
One step gives M(s_j) = [y_a', y_b' − y_a'] (the map is linear: M (0, 1) = M (1, 1) − M (1, 0);
x = 0 is avoided, a zero-length spring has no direction). Changing the stiffnesses
(`Springs.set_springs`) does not recompile.

`RunMonitor`, a post-step pass, follows each particle's log |y| through a run: it records the
largest log |y| over the second and the last quarter of the run, and rescales y to unit size
after every step (the system is linear), keeping the scale in `log_scale`, so a growing
mode never overflows nor trips the watchdog, and a decaying one never underflows.
"""
import math

import numpy as np
import taichi as ti

from ..fields import FieldArena, adopt
from ..scene import Scene

@ti.data_oriented
class RunMonitor:
    writes = ()

    def __init__(self, n: int):
        arena = FieldArena()
        self.log_scale = arena.scalar(ti.f64, n)
        """log of the factor y was divided by, per particle"""
        self.second = arena.scalar(ti.f64, n)
        """max log|y| over steps [N/4, N/2) of the run"""
        self.last = arena.scalar(ti.f64, n)
        """max log|y| over steps [3N/4, N)"""
        self.steps = arena.scalar(ti.i64, ())
        arena.finalize()
        adopt(self, arena)

    def start(self, steps: int) -> None:
        self.steps[None] = steps
        self.log_scale.fill(0)
        self.second.fill(-math.inf)
        self.last.fill(-math.inf)

    @ti.func
    def post_step(self, system, step, h):
        s = system.state
        q = self.steps[None] // 4
        for i in range(s.n):
            if self.steps[None] > 0 and s.get("inv_mass", i) > 0:  # off (steps = 0) for the maps
                r = ti.sqrt(s.x[i].dot(s.x[i]) + s.v[i].dot(s.v[i]))
                log_r = ti.cast(ti.log(ti.max(r, 1e-300)), ti.f64) + self.log_scale[i]
                if step >= q and step < 2 * q:
                    self.second[i] = ti.max(self.second[i], log_r)
                elif step >= 3 * q:
                    self.last[i] = ti.max(self.last[i], log_r)
                if r > 0:
                    s.x[i] = s.x[i] / r
                    s.v[i] = s.v[i] / r
                    self.log_scale[i] += ti.cast(ti.log(r), ti.f64)


class OscillatorBank:
    def __init__(self, integrator: str, count: int):
        from ..simulation import Simulation

        self.count = count
        n = 1 + 2 * count
        scene = Scene.create(dt=1.0, steps=1, integrator=integrator, precision="f64", position_limit=1e12)
        velocity = [[0.0, 0.0, 0.0]] + [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]] * count
        scene.add_particles(position=[[0.0, 0.0, 0.0]] + [[1.0, 0.0, 0.0]] * (2 * count), velocity=velocity,
                            mass=1.0, pinned=[0])
        scene.add_springs(pairs=[[j, 0] for j in range(1, n)], ks=1.0, rest_length=0.0)
        self.monitor = RunMonitor(n)
        self.sim = Simulation(scene, passes=[self.monitor])

    def _set(self, s: np.ndarray) -> None:
        s = np.asarray(s, np.float64)
        if s.shape != (self.count,):
            raise ValueError(f"expected {self.count} values of ωh, got {s.shape}")
        self.sim.reset()
        self.sim.springs.set_springs(ks=np.repeat(s * s, 2))

    def run(self, s, steps: int, every: int = 0) -> list:
        """From the start, `steps` steps at ωh = s_j (monitor off); the frames every `every` steps."""
        self._set(s)
        self.monitor.start(0)
        return self.sim.step(steps, every)

    def maps(self, s) -> np.ndarray:
        """M(ωh = s_j), (K, 2, 2), from one engine step."""
        self._set(s)
        self.monitor.start(0)
        self.sim.step(1)
        x, v = self.sim.positions()[1:, 0], self.sim.velocities()[1:, 0]
        a = np.stack([x[0::2], v[0::2]], axis=1)
        b = np.stack([x[1::2], v[1::2]], axis=1)
        return np.stack([a, b - a], axis=2)

    def growth(self, s, steps: int) -> np.ndarray:
        """log(max|y| over the last quarter / max|y| over the second quarter) of a `steps`-step run
        from y = (1, 0) at each ωh = s_j, (K,)."""
        self._set(s)
        self.monitor.start(steps)
        self.sim.step(steps)
        return self.monitor.last.to_numpy()[1::2] - self.monitor.second.to_numpy()[1::2]


def radius(maps: np.ndarray) -> np.ndarray:
    """Spectral radius of each map, (K,)."""
    return np.abs(np.linalg.eigvals(maps)).max(axis=1)


def largest(bank: OscillatorBank, stable, lo: float = 1e-2, hi: float = 100.0, passes: int = 3) -> float:
    """Largest ωh up to which `stable(bank, s) -> (K,) bool` holds: on K log-spaced values in
    [lo, hi], then `passes − 1` times on K values across the bracketing interval (0.0: unstable
    at lo; inf: stable up to hi)."""
    grid = np.geomspace(lo, hi, bank.count)
    ok = stable(bank, grid)
    if not ok[0]:
        return 0.0
    if ok.all():
        return math.inf
    for _ in range(passes - 1):
        j = int(np.argmin(ok))
        grid = np.linspace(grid[j - 1], grid[j], bank.count)
        ok = stable(bank, grid)
        ok[0] = True  # the left end was stable in the pass before
    return float(grid[int(np.argmin(ok)) - 1] if not ok.all() else grid[-1])
