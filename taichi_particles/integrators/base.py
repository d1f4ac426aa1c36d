"""ODE solvers for phase space y = (x, v), ẏ = (v, f/m).

An integrator only sees the solver interface: the state's `x` and `v`
fields, scratch fields it asks for, and the derivative (dx, dv) = (v, f/m)
that the particle system evaluates at the *current* contents of x and v.
A step is `stages` derivative evaluations; after evaluation k the system
calls `stage(k, i, dx, dv, dt)` for every particle i. Multi-stage methods
keep the start-of-step state in scratch and write each intermediate state
into x and v, where the next evaluation reads it.

Only dyadic literals (0.5, 2, 6 as a divisor...) appear in the formulas, so
float64 scenes stay exact whatever Taichi's default float is.
"""

import taichi as ti

INTEGRATORS: dict[str, type] = {}


def register_integrator(name: str):
    """Class decorator: make an integrator usable as `integrator = "<name>"`."""

    def register(cls):
        cls.name = name
        INTEGRATORS[name] = cls
        return cls

    return register


@ti.data_oriented
class Integrator:
    order: int = 1
    """formal order of accuracy"""
    stages: int = 1
    """derivative evaluations per step"""
    scratch: tuple[str, ...] = ()
    """names of extra per-particle 3-vector fields the method needs"""

    def __init__(self, state, arena):
        self.x, self.v = state.x, state.v
        for name in self.scratch:
            setattr(self, name, arena.vector(3, state.real, state.n))

    @ti.func
    def stage(self, k: ti.template(), i, dx, dv, dt):
        raise NotImplementedError
