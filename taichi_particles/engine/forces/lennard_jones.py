"""Lennard-Jones: the pair potential of noble-gas atoms, and the classroom's model liquid.

With s = σ / r (r = |x_i − x_j|),

    U(r) = 4ε (s¹² − s⁶)                         [J]    minimum −ε at r = 2^{1/6} σ
    f_i  = 24ε (2 s¹² − s⁶) / r² · (x_i − x_j)   [N]    (f = −∇U)

cut off at rc (default 2.5 σ). `shift` says what happens at rc:

- "none": U and f jump to 0 there (LAMMPS's lj/cut; energy drifts a little at each crossing);
- "energy": U(r) − U(rc), so U is continuous (the force still jumps);
- "force": f(r) − f(rc) along r̂, and U(r) − U(rc) + (r − rc) F(rc), F(rc) = 24ε(2 s_c¹² − s_c⁶)/rc:
  both continuous, the choice for long NVE runs.

In reduced units (ε = σ = m = 1, k_B = 1) time is in σ √(m/ε), temperature in ε/k_B:
LAMMPS's in.lj benchmark is fcc at density 0.8442 and T = 1.44 with dt = 0.005.
"""
import taichi as ti
from pydantic import Field, model_validator
from typing import Literal

from ...types import Real
from .base import ParamsModel, register_force
from .spatial import SpatialForce


@register_force("lennard_jones")
@ti.data_oriented
class LennardJones(SpatialForce):
    class Params(ParamsModel):
        epsilon: Real = Field(default=1.0, gt=0)
        """ε: depth of the well [J], > 0"""
        sigma: Real = Field(default=1.0, gt=0)
        """σ: where U crosses zero [m], > 0"""
        cutoff: Real | None = Field(default=None, gt=0)
        """rc [m]: pairs farther apart feel nothing (default 2.5 σ)"""
        shift: Literal["none", "energy", "force"] = "none"
        """what U and f do at rc (see the module docstring)"""

        @model_validator(mode="after")
        def _reasonable_cutoff(self):
            if self.cutoff is not None and self.cutoff < self.sigma:
                raise ValueError(f"cutoff: {self.cutoff:g} is below sigma = {self.sigma:g}, inside the repulsive core")
            return self

    @classmethod
    def cutoff(cls, params) -> float:
        return params.cutoff if params.cutoff is not None else 2.5 * params.sigma

    def prepare(self, name: str, value):
        return 0.0 if name == "shift" else value  # a compile-time choice, not a number

    def __init__(self, params, real, arena):
        super().__init__(params.model_copy(update={"cutoff": type(self).cutoff(params)}), real, arena)
        self.shift_kind = params.shift

    @ti.func
    def terms(self, r2):
        """(s⁶, s¹²) with s = σ/r at r² = r2."""
        sigma = self.sigma[None]
        s2 = sigma * sigma / r2
        s6 = s2 * s2 * s2
        return s6, s6 * s6

    @ti.func
    def magnitude_at_cutoff(self):
        """F(rc) = 24ε (2 s_c¹² − s_c⁶) / rc [N], the force's size at the cutoff."""
        s6, s12 = self.terms(self.rc2[None])
        return 24 * self.epsilon[None] * (2 * s12 - s6) / self.rc_value[None]

    @ti.func
    def pair_force(self, i, j, d, r2):
        s6, s12 = self.terms(r2)
        scale = 24 * self.epsilon[None] * (2 * s12 - s6) / r2
        if ti.static(self.shift_kind == "force"):
            scale -= self.magnitude_at_cutoff() / ti.sqrt(r2)
        return scale * d

    @ti.func
    def pair_potential(self, i, j, r2):
        s6, s12 = self.terms(r2)
        u = 4 * self.epsilon[None] * (s12 - s6)
        if ti.static(self.shift_kind != "none"):
            c6, c12 = self.terms(self.rc2[None])
            u -= 4 * self.epsilon[None] * (c12 - c6)
            if ti.static(self.shift_kind == "force"):
                u += (ti.sqrt(r2) - self.rc_value[None]) * self.magnitude_at_cutoff()
        return u
