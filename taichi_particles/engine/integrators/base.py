"""ODE solvers for phase space y = (x, v), ẏ = (v, f/m). The solver owns the step.

`Integrator.step(system, step, h, check)` advances every living particle by h.
It sees only the solver interface of the particle system: `accumulate_forces()`
(n-ary forces into state.f), `derivative(i, x, v)` -> (dx, dv) = (v, f/m),
`after_step(i, x, v, h, step, check)` (collision response, aging, watchdog),
`live_end()` (every slot from there on is dead: its loops may stop there),
and the state's fields.

Explicit methods derive from `StagedIntegrator`, whose `step` is the fused
stage loop: for each of the method's `stages` derivative evaluations, the
n-ary forces are accumulated, then one loop over particles loads (x, v), calls
`stage(k, i, x, v, dx, dv, h)` and stores the result, where the next
evaluation reads it. Multi-stage methods keep the start-of-step state in
scratch fields. A method that needs global passes (implicit Euler: forces,
Jacobian products, a conjugate-gradient solve, the update) overrides `step`
with its own sequence of loops, or sets `fused = False` and writes `step` in
Python, launching its own kernels.

Only dyadic literals (0.5, 2, 6 as a divisor...) appear in the formulas, so
float64 scenes stay exact whatever Taichi's default float is.
"""

import taichi as ti

from ... import registry
from ...registry import INTEGRATORS  # noqa: F401  (the package hands it on)
from ..lanes import narrow, widen


@ti.data_oriented
class Integrator:
    order: int = 1
    """formal order of accuracy"""
    stages: int = 1
    """derivative evaluations per step"""
    scratch: tuple[str, ...] = ()
    """names of extra per-particle 3-vector fields the method needs"""
    fused: bool = True
    """True: `step` is a @ti.func run inside the system's step kernels (so many small
    steps can run in one serial launch). False: `step(system, step, h, check)` is Python
    that launches its own kernels, between the system's pre- and post-step kernels; those
    kernels take h as ti.f64 and read it as `system.step_length(h)` (the scene's precision).
    A fused method may also give a Python `launch(system, step, h, check)`: the parallel
    path then uses it (global passes, one launch each) and the serial path the @ti.func."""

    symplectic: bool = False
    """whether the method is symplectic (the classroom checker then holds it to a bounded energy)"""
    one_step = None
    """the method on the linear test system ẏ = A y, y = (x, v), as numpy: a staticmethod
    `one_step(A (2, 2), y (N, 2), h (N,)) -> y' (N, 2)`, vectorised over h, transcribing `stage`
    (including how it evaluates velocity-dependent forces). stability.py derives the method's
    stable steps from it (`check`); the classroom checker holds the engine's step to it. None:
    no linear model (`check` says so)."""
    iterative: bool = False
    """whether each step solves a linear system iteratively (CG: `tolerance`, `max_iterations`)"""
    launch = None
    """a fused method's optional Python `launch(system, step, h, check)`: the parallel path then
    runs it (global passes, one launch each) instead of `step` inside the system's kernel"""

    def __init__(self, state, arena):
        self.layout = arena.layout
        """the arena's worlds (arena.WorldLayout; one in a plain Simulation)"""
        for name in self.scratch:
            setattr(self, name, arena.vector(3, state.real, state.n))

    def configure(self, settings) -> None:
        """Take what the method reads from the scene's [simulation] table (`settings`, a
        SimulationSpec), before compiling: implicit Euler's CG settings."""

    def bind(self, parts, serial: bool) -> None:
        """Before compiling, once the system knows its parts (parts.Parts) and its path (`serial`):
        choose what depends on them (implicit Euler: which forces are implicit, the preconditioner)."""

    def restart(self) -> None:
        """The state or the forces changed outside a step (Simulation.reset, set_param): forget
        what the method carries from one step to the next (velocity Verlet's last forces)."""

    def before_advance(self, system, h: float) -> None:
        """Before each call's steps of length h [s] (implicit Euler: a multigrid hierarchy, built once)."""

    def summary(self) -> str:
        """What the run summary says of the method (implicit Euler: its formulation and CG counts); "" for nothing."""
        return ""

    @ti.func
    def step(self, system, step, h, check: ti.template()):
        """Advance every living particle by h [s]; `check`: run the watchdog on the result."""
        raise NotImplementedError


class StagedIntegrator(Integrator):
    """The default step of explicit methods: `stages` fused passes over the particles."""

    @ti.func
    def step(self, system, step, h, check: ti.template()):
        state = system.state
        for k in ti.static(range(self.stages)):
            if ti.static(not self.reuses_forces(k)):
                system.accumulate_forces()
            if ti.static(self.layout.worlds == 1):
                for i in range(system.live_end()):  # every slot above is dead
                    self.particle_stage(system, k, i, step, h, check)
            elif ti.static(self.layout.in_world_loop):  # inside a loop over worlds (system.steps_serial):
                w = self.layout.current                   # world w's slots only
                for i in range(w * self.layout.size, (w + 1) * self.layout.size):
                    self.particle_stage(system, k, i, step, h, check)
            else:  # batched worlds: world by world, each world's parameters fixed in the inner loop
                for w in range(self.layout.worlds):
                    ti.static(self.layout.enter(w))
                    for i in range(w * self.layout.size, (w + 1) * self.layout.size):
                        self.particle_stage(system, k, i, step, h, check)
                    ti.static(self.layout.leave())

    @ti.func
    def particle_stage(self, system, k: ti.template(), i, step, h, check: ti.template()):
        """Stage k for particle i, in registers from load to store (one read and one write of
        x and v per stage); after the last stage, collisions, after-step passes, the watchdog."""
        state = system.state
        if ti.static(system.sweeps_now()):
            self.swept_stage(system, i, step, h, check)
        elif state.is_alive(i):
            x, v = state.x[i], state.v[i]
            dx, dv = v, v
            if ti.static(self.reuses_forces(k)):
                dv = self.carried(i)
            else:
                dx, dv = system.derivative(i, x, v)
                system.clear_force(i)
            x, v = self.stage(k, i, x, v, dx, dv, h)
            if ti.static(k == self.stages - 1):
                x, v = system.after_step(i, x, v, h, step, check)
            state.x[i], state.v[i] = x, v

    @ti.func
    def swept_stage(self, system, i, step, h, check: ti.template()):
        """The stage of particle i in a sweep (system.py; one-stage methods): x and v as
        4-vectors (x, y, z, 0) (lanes.py), read from and stored to the swept forces' copies."""
        if system.state.is_alive(i):
            x, v = system.swept_state(i)
            dx, dv = system.swept_derivative(i, x, v)
            system.clear_force(i)
            x, v = self.stage(0, i, x, v, dx, dv, h)
            if ti.static(system.has_after_step(check)):
                x3, v3 = system.after_step(i, narrow(x), narrow(v), h, step, check)
                x, v = widen(x3), widen(v3)
            system.swept_store(i, x, v, check)

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, h):
        """Stage k for particle i at state (x, v) with derivative (dx, dv): returns the new (x, v)."""
        raise NotImplementedError

    def reuses_forces(self, k: int) -> bool:
        """Whether stage k takes its acceleration from `carried` instead of evaluating the forces
        (velocity Verlet's first-same-as-last); compiled in."""
        return False

    @ti.func
    def carried(self, i):
        """Particle i's acceleration [m/s²] carried from the previous step (when `reuses_forces`)."""
        raise NotImplementedError


def register_integrator(name: str):
    """Class decorator: make `cls`, an Integrator subclass, usable as `integrator = name` (registry.py
    keeps the table)."""
    return registry.checked(registry.register_integrator(name), f'@register_integrator("{name}")', Integrator,
                            "an integrator: derive it from StagedIntegrator or Integrator")
