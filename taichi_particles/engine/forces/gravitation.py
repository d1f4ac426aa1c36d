"""Newtonian gravitation between the particles (star clusters, galaxies).

With d = x_i − x_j, r = |d|, masses m_i, m_j and the Plummer softening ε (which keeps close
encounters finite, as collisionless stellar dynamics wants):

    f_i = −G m_i m_j d / (r² + ε²)^{3/2}        [N]
    U   = −G m_i m_j / √(r² + ε²)               [J]   (each pair once)

Every pair is summed (exact, O(N²) a step; open space only). In N-body units G = M = R = 1.
The virial theorem for a cluster in equilibrium: 2K + Σ x_i·f_i = 0, which is 2K + W = 0 (W the
total potential energy) only without softening: keep ε small against the cluster's scale radius
when 2K/|W| is the test (at ε = 0.085 a a Plummer sphere's ratio settles about 1.5 % below 1).
"""
import math

import taichi as ti
from pydantic import Field

from ...types import Real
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

    @classmethod
    def cutoff(cls, params) -> float:
        return math.inf

    @ti.func
    def pair_force(self, i, j, d, r2):
        s2 = r2 + self.softening[None] * self.softening[None]
        mm = self.state.get("mass", i) * self.state.get("mass", j)
        return d * (-self.G[None] * mm / (s2 * ti.sqrt(s2)))

    @ti.func
    def pair_potential(self, i, j, r2):
        mm = self.state.get("mass", i) * self.state.get("mass", j)
        return -self.G[None] * mm / ti.sqrt(r2 + self.softening[None] * self.softening[None])
