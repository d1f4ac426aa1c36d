"""The integrator checks' test problems in one float64 Simulation (one compilation per
integrator): a bank of K independent oscillators ẍ = −ω_j² d (d = x − A), for the one-step map
and the stability runs at K values of ωh at once, and the Kepler orbit (bench/problems.py:
e = 0.5, a = 1, GM = 1, T = 2π, from perihelion).

    particle 0           the Kepler body, under central_gravity (f = −GM m r/|r|³, centre 0),
                         mass 2^40 kg (a power of 2: f/m is exact; the trap barely moves it)
    particle 1           the oscillators' pinned anchor A = (0, 0, 10) m
    particles 2 … 2K+1   at A + (1, 0, 0) with v = 0 (the "a" copies, even indices) or
                         v = (1, 0, 0) (the "b" copies), step h = 1 s, so ωh = ω_j = s_j

The oscillators' force, by the integrator's kind:

    "trap"     a staged (explicit) method, whose forces only enter through the derivative:
               the unary checker_trap (trap.py), f = −k d with k = 1 N/m, and mass
               m_j = 1/s_j² kg (a unary force compiles into the stage loop: about 1/3 of the
               compile time of a spring pass per stage)
    "springs"  any other (implicit Euler, a method with its own `step`: it may use the
               n-ary forces' Jacobians): a zero-rest-length spring of k = s_j² N/m to the
               anchor, m = 1 kg

The two problems share no force: a bank run sets GM = 0 (`set_param`), a Kepler run sets the
oscillators' k = 0 (`set_param` or `Springs.set_springs`); the anchor sits 10 m off the
orbit's plane, so neither leaks into the other (the Kepler body flies through a bank run,
the oscillators drift by < 0.1 m in a Kepler run). Step sizes change by `set_dt`: nothing
recompiles.

One step gives M(s_j) = [y_a', y_b' − y_a'] with y = (x − A, v) (the map is linear:
M (0, 1) = M (1, 1) − M (1, 0); y = 0 is avoided, a zero-length spring has no direction).

`RunMonitor`, a post-step pass, follows each oscillator's log |y| through a run: it records the
largest log |y| over the second and the last quarter of the run, and rescales y to unit size
after every step (the system is linear), keeping the scale in `log_scale`, so a growing
mode never overflows nor trips the watchdog, and a decaying one never underflows.
"""
import math

import numpy as np
import taichi as ti

from ...engine.arena import FieldArena, adopt
from ...engine.parts import Part
from ...engine.integrators import INTEGRATORS, StagedIntegrator
from ...scene import Scene
from . import trap  # noqa: F401  (registers checker_trap)

KEPLER, ANCHOR, FIRST = 0, 1, 2
"""indices: the Kepler body, the anchor, the first oscillator"""
ANCHOR_AT = (0.0, 0.0, 10.0)
"""A [m]: off the Kepler orbit's plane (|r| ≥ 10: GM/r² ≤ 0.01 m/s² on the oscillators)"""
KEPLER_MASS = 2.0**40
"""[kg]: a power of 2 (m · (1/m) = 1 exactly, as for 1 kg); under the trap (k = 1 N/m) ω = 2^-20 /s"""


def oscillator_force(cls) -> str:
    """"trap" for a method that only sees forces through the staged derivative, else "springs"."""
    staged = issubclass(cls, StagedIntegrator) and cls.step is StagedIntegrator.step and cls.fused
    return "trap" if staged else "springs"


@ti.data_oriented
class RunMonitor(Part):
    writes = ()

    def __init__(self, n: int, first: int, anchor):
        arena = FieldArena()
        self.first, self.anchor = first, tuple(anchor)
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
        a = ti.Vector(self.anchor, dt=s.real)
        for i in range(self.first, s.n):
            if self.steps[None] > 0:  # off (steps = 0) for the maps and plain runs
                d = s.x[i] - a  # y = (x − A, v)
                r = ti.sqrt(d.dot(d) + s.v[i].dot(s.v[i]))
                log_r = ti.cast(ti.log(ti.max(r, 1e-300)), ti.f64) + self.log_scale[i]
                if step >= q and step < 2 * q:
                    self.second[i] = ti.max(self.second[i], log_r)
                elif step >= 3 * q:
                    self.last[i] = ti.max(self.last[i], log_r)
                if r > 0:
                    s.x[i] = a + d / r
                    s.v[i] = s.v[i] / r
                    self.log_scale[i] += ti.cast(ti.log(r), ti.f64)


class OscillatorBank:
    """The bank of `count` oscillators and the Kepler body in one Simulation (see the module)."""

    def __init__(self, integrator: str, count: int):
        from ...engine.simulation import Simulation
        from ..bench.problems import K_A, K_E, K_GM

        self.count, self.gm = count, K_GM
        self.kind = oscillator_force(INTEGRATORS[integrator])
        n = FIRST + 2 * count
        self.anchor = np.array(ANCHOR_AT)
        v_peri = math.sqrt(K_GM / K_A * (1 + K_E) / (1 - K_E))
        scene = Scene.create(dt=1.0, steps=1, integrator=integrator, precision="f64", position_limit=1e12)
        position = [[K_A * (1 - K_E), 0.0, 0.0], list(ANCHOR_AT)] + [list(self.anchor + [1, 0, 0])] * (2 * count)
        velocity = [[0.0, v_peri, 0.0], [0.0, 0.0, 0.0]] + [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]] * count
        scene.add_particles(position=position, velocity=velocity, mass=[KEPLER_MASS, 1.0] + [1.0] * (2 * count),
                            pinned=[ANCHOR])
        scene.add_force("central_gravity", gm=K_GM)
        if self.kind == "trap":
            scene.add_force("checker_trap", k=1.0, center=ANCHOR_AT)
        else:
            scene.add_springs(pairs=[[j, ANCHOR] for j in range(FIRST, n)], ks=1.0, rest_length=0.0)
        self.monitor = RunMonitor(n, FIRST, ANCHOR_AT)
        self.sim = Simulation(scene, passes=[self.monitor])

    # -- the oscillators ---------------------------------------------------------------------
    def _set(self, s: np.ndarray) -> None:
        s = np.asarray(s, np.float64)
        if s.shape != (self.count,):
            raise ValueError(f"expected {self.count} values of ωh, got {s.shape}")
        self.sim.reset()
        self.sim.set_dt(1.0)
        self.sim.set_param("forces.0.gm", 0.0)  # no gravity on the bank (the Kepler body flies freely)
        k = np.repeat(s * s, 2)  # ω_j² = k/m
        if self.kind == "trap":  # k = 1 N/m: m_j = 1/ω_j²
            self.sim.set_param("forces.1.k", 1.0)
            state = self.sim.state
            for name, values in (("mass", 1 / k), ("inv_mass", k)):
                column = np.array(state.initial[name], np.float64)
                column[FIRST:] = values
                state.fields[name].from_numpy(column.astype(state.numpy_float))
        else:  # m = 1 kg: k_j = ω_j²
            self.sim.springs.set_springs(ks=k)

    def y(self, frame: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(x − A, v) of the oscillators, each (2K, 3), now or in a recorded frame."""
        x = self.sim.positions() if frame is None else frame["x"]
        v = self.sim.velocities() if frame is None else frame["v"]
        return x[FIRST:] - self.anchor, v[FIRST:]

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
        x, v = (y[:, 0] for y in self.y())
        a = np.stack([x[0::2], v[0::2]], axis=1)
        b = np.stack([x[1::2], v[1::2]], axis=1)
        return np.stack([a, b - a], axis=2)

    def growth(self, s, steps: int) -> np.ndarray:
        """log(max|y| over the last quarter / max|y| over the second quarter) of a `steps`-step run
        from y = (1, 0) at each ωh = s_j, (K,)."""
        self._set(s)
        self.monitor.start(steps)
        self.sim.step(steps)
        return self.monitor.last.to_numpy()[FIRST::2] - self.monitor.second.to_numpy()[FIRST::2]

    # -- the Kepler orbit --------------------------------------------------------------------
    def kepler(self, h: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """x [m], v [m/s] (3,) of the Kepler body after `steps` steps of h [s] from perihelion
        (springs off; raises SimulationBlowUp if the watchdog fired)."""
        self.sim.reset()
        self.sim.set_dt(h)
        self.sim.set_param("forces.0.gm", self.gm)
        if self.kind == "trap":
            self.sim.set_param("forces.1.k", 0.0)
        else:
            self.sim.springs.set_springs(ks=0.0)
        self.monitor.start(0)
        self.sim.step(steps)
        return self.sim.positions()[KEPLER], self.sim.velocities()[KEPLER]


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
