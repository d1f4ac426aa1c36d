"""ODE solvers for phase space y = (x, v), ẏ = (v, f/m).

An integrator maps state to state and sees only the solver interface: the
particle's phase-space state (x, v), the derivative (dx, dv) = (v, f/m) that
the particle system evaluated there, and scratch fields it asks for. A step
is `stages` derivative evaluations; after evaluation k the system calls
`x, v = stage(k, i, x, v, dx, dv, dt)` for every particle i and stores the
result, where the next evaluation reads it. Multi-stage methods keep the
start-of-step state in scratch and return each intermediate state.

Only dyadic literals (0.5, 2, 6 as a divisor...) appear in the formulas, so
float64 scenes stay exact whatever Taichi's default float is.
"""

import taichi as ti

from ..registry import registry

INTEGRATORS, register_integrator = registry("name")
"""Integrators usable as `integrator = "<name>"`; `@register_integrator("name")` adds one."""


@ti.data_oriented
class Integrator:
    order: int = 1
    """formal order of accuracy"""
    stages: int = 1
    """derivative evaluations per step"""
    scratch: tuple[str, ...] = ()
    """names of extra per-particle 3-vector fields the method needs"""

    def __init__(self, state, arena):
        for name in self.scratch:
            setattr(self, name, arena.vector(3, state.real, state.n))

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, dt):
        """Stage k for particle i at state (x, v) with derivative (dx, dv): returns the new (x, v)."""
        raise NotImplementedError
