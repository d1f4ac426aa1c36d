"""Model: the parts of a scene that define its physics and stay put during a run
(the force, collider and pass objects, the watchdog bound). Per-particle
values, masses included, are in State (record.py declares them)."""
from dataclasses import dataclass, field

import taichi as ti


@ti.data_oriented
@dataclass
class Model:
    unary: list
    """unary force objects, inlined into the per-particle derivative"""
    nary: list
    """n-ary force objects (springs, ...): each adds into state.f with its own loop"""
    colliders: list
    """collider objects: contact force in the derivative, response after the step"""
    after_step: list = field(default_factory=list)
    """per-particle passes fused after the last stage (aging, ...): after_step(state, i, x, v, h) -> (x, v)"""
    pre_step: list = field(default_factory=list)
    """global passes before a step (emitters give birth): pre_step(system, step, h)"""
    post_step: list = field(default_factory=list)
    """global passes after a step: post_step(system, step, h)"""
    looks: list = field(default_factory=list)
    """passes that compute what a frame shows (ages, emitters' colour, opacity over life) when a
    frame is taken, not every step: looks(state), a @ti.func with its own loop"""
    hit_listeners: list = field(default_factory=list)
    """told of collisions (emitters' on_collision rules): has_rule(k) -> bool, on_hit(state, i, k) @ti.func"""
    position_limit: float = 1e5
    """watchdog bound on |x| [m], compiled in"""
    dt: float = 1e-3
    """time step [s]; a kernel argument, so `Simulation.set_dt` does not recompile"""
    substeps: int = 1
    """integrator steps of length dt/substeps per step (a runtime setting, no recompile)"""
    frozen_h: object = None
    """in a run that nothing tunes: the integrator step h [s] as a constants.Frozen, compiled in"""

    @property
    def frozen(self) -> bool:
        return self.frozen_h is not None

    def parts(self) -> list:
        """Every object with parameters or data to upload."""
        parts = [*self.unary, *self.nary, *self.colliders, *self.after_step, *self.pre_step, *self.post_step,
                 *self.hit_listeners, *self.looks]
        return list({id(p): p for p in parts}.values())  # an emitter is in several lists: once each

    def writes(self) -> set[str]:
        """Record attributes the passes change during a run (x and v by the integrator)."""
        names = {"x", "v"}
        for part in self.parts():
            names |= set(getattr(part, "writes", ()))
        return names
