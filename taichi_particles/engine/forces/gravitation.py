"""Newtonian gravitation between the particles (star clusters, galaxies).

With d = x_i − x_j, r = |d|, masses m_i, m_j and the Plummer softening ε (which keeps close
encounters finite, as collisionless stellar dynamics wants):

    f_i = −G m_i m_j d / (r² + ε²)^{3/2}        [N]
    U   = −G m_i m_j / √(r² + ε²)               [J]   (each pair once)

method = "all_pairs" (the default) sums every pair (exact, O(N²) a step; open space only);
method = "barnes_hut" walks an octree-like radix tree rebuilt on the device each step
(engine/barnes_hut.py: the softened monopole and quadrupole of each node with l/(d − δ) < θ,
exact pairs in the small ones; O(N log N)), its force error against every pair measured as a
function of the opening angle θ in docs/bench/barnes_hut.md. In N-body units G = M = R = 1.
The virial theorem for a cluster in equilibrium: 2K + Σ x_i·f_i = 0, which is 2K + W = 0 (W the
total potential energy) only without softening: keep ε small against the cluster's scale radius
when 2K/|W| is the test (at ε = 0.085 a a Plummer sphere's ratio settles about 1.5 % below 1).
"""
import math
from typing import Literal

import taichi as ti
from pydantic import Field

from ...types import Real
from ..barnes_hut import BarnesHutTree
from .base import ParamsModel, register_force
from .spatial import SpatialForce


@register_force("gravitation")
@ti.data_oriented
class Gravitation(SpatialForce):
    class Params(ParamsModel):
        G: Real = Field(default=6.674e-11, gt=0)
        """gravitational constant [m³/(kg·s²)] (1 in N-body units)"""
        softening: Real = Field(default=0.0, ge=0)
        """Plummer ε [m]"""
        method: Literal["all_pairs", "barnes_hut"] = "all_pairs"
        """"all_pairs": every pair, exact; "barnes_hut": a tree (opening angle `theta`), for large N"""
        theta: Real = Field(default=0.7, gt=0)
        """opening angle θ (barnes_hut): a node of size l is one multipole when l/(d − δ) < θ"""

    @classmethod
    def cutoff(cls, params) -> float:
        return math.inf

    def prepare(self, name: str, value):
        return 0.0 if name == "method" else value  # compile-time choice

    def __init__(self, params, real, arena):
        super().__init__(params, real, arena)
        self.method_kind = params.method
        """the method, compiled in ("all_pairs" or "barnes_hut")"""
        self.tree_arena = arena

    def link(self, parts: list) -> None:
        super().link(parts)
        if self.method_kind == "barnes_hut":
            n = self.grid.n
            self.tree = BarnesHutTree(self.tree_arena, self.real, n)
            # the step's cost estimate (~10³ terms a body), at least 10⁶: the parallel path even for a few
            # bodies (LLVM takes minutes over the tree's passes inlined into the serial launch)
            self.pair_count = max(n * min(n, 2000), 10**6)

    @ti.func
    def accumulate(self, state):
        if ti.static(self.method_kind == "barnes_hut"):
            self.tree.build(state, self.theta[None])
            self.tree.add_forces(state, self.G[None], self.softening[None])
        else:
            SpatialForce.accumulate(self, state)

    @ti.func
    def potential(self, state, total: ti.template(), k):
        if ti.static(self.method_kind == "barnes_hut"):
            self.tree.build(state, self.theta[None])
            self.tree.add_potential(state, self.G[None], self.softening[None], total, k)
        else:
            SpatialForce.potential(self, state, total, k)

    @ti.func
    def pair_force(self, i, j, d, r2):
        s2 = r2 + self.softening[None] * self.softening[None]
        mm = self.state.get("mass", i) * self.state.get("mass", j)
        return d * (-self.G[None] * mm / (s2 * ti.sqrt(s2)))

    @ti.func
    def pair_potential(self, i, j, r2):
        mm = self.state.get("mass", i) * self.state.get("mass", j)
        return -self.G[None] * mm / ti.sqrt(r2 + self.softening[None] * self.softening[None])
