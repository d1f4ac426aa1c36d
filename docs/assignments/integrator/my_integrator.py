"""Assignment 3: the leapfrog integrator (kick–drift–kick). Fill in the part marked TODO.

    v½ = v + ½ h a(x),    x' = x + h v½,    v' = v½ + ½ h a(x').

The engine calls `stage` twice per step for every particle: stage 0 with dv = a(x) at the start
of the step, stage 1 with dv = a at the (x, v) stage 0 returned. Each returns the new (x, v).

Check it: taichi-particles grade docs/assignments/integrator/my_integrator.py
"""
import taichi as ti

from taichi_particles import StagedIntegrator, register_integrator


@register_integrator("leapfrog")
class Leapfrog(StagedIntegrator):
    order, stages = 2, 2  # the checker measures the order; two force evaluations per step
    symplectic = True  # the checker expects bounded energy over 100 periods

    @ti.func
    def stage(self, k: ti.template(), i, x, v, dx, dv, h):
        if ti.static(k == 0):  # dv = a(x)
            pass  # TODO: the first kick and the drift
        else:  # dv = a(x'), v = v½
            pass  # TODO: the second kick
        return x, v
