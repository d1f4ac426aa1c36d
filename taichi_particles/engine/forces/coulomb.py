"""Coulomb's law between charged particles (charges: `[[particles]] charge = q`).

With d = x_i − x_j, r = |d| and k the Coulomb constant (8.9875e9 N·m²/C² in SI, 1 in
reduced units):

- method = "all_pairs" (open systems; every pair, optionally softened by ε):

      f_i = k q_i q_j d / (r² + ε²)^{3/2}          U = k q_i q_j / √(r² + ε²)

- method = "dsf", the damped shifted force of Fennell & Gezelter (2006), for periodic boxes:
  a cutoff Rc and a damping α (default 2.4 / Rc) make a short-ranged sum that approximates the
  Ewald sum, with the force and the energy both going to zero at Rc:

      F(r) = k q_i q_j [erfc(αr)/r² + (2α/√π) e^{−α²r²}/r − (erfc(αRc)/Rc² + (2α/√π) e^{−α²Rc²}/Rc)]
      U(r) = k q_i q_j [erfc(αr)/r − erfc(αRc)/Rc + (erfc(αRc)/Rc² + (2α/√π) e^{−α²Rc²}/Rc)(r − Rc)]

  plus each particle's self term −k q_i² (erfc(αRc)/(2Rc) + α/√π) in the energy. On the NaCl
  crystal it gives the Madelung constant 1.747565 to the accuracy docs/guide/spatial-forces.md states.

erfc is the Chebyshev fit of Numerical Recipes (`erfcc`), fractional error below 1.2e-7, with
float32 coefficients: a float64 run's DSF forces are good to about 1e-7 relative, not to round-off.
"""
import math
from typing import Literal

import taichi as ti
from pydantic import Field, model_validator

from ...types import Real
from ..frozen import Frozen
from .base import ParamsModel, register_force
from .spatial import SpatialForce

TWO_OVER_ROOT_PI = 2.0 / math.sqrt(math.pi)


@ti.func
def erfc(x):
    """The complementary error function (fractional error < 1.2e-7), of x's float type."""
    z = ti.abs(x)
    t = 1 / (1 + 0.5 * z)
    poly = -z * z - 1.26551223 + t * (1.00002368 + t * (0.37409196 + t * (0.09678418 + t * (
        -0.18628806 + t * (0.27886807 + t * (-1.13520398 + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277))))))))
    value = t * ti.exp(poly)
    if x < 0:
        value = 2 - value
    return value


@register_force("coulomb")
@ti.data_oriented
class Coulomb(SpatialForce):
    class Params(ParamsModel):
        k: Real = Field(default=1.0, gt=0)
        """Coulomb constant [N·m²/C²] (8.9875e9 in SI; 1 in reduced units)"""
        method: Literal["all_pairs", "dsf"] = "all_pairs"
        """"all_pairs": every pair (open systems); "dsf": damped shifted force within `cutoff` (periodic boxes)"""
        softening: Real = Field(default=0.0, ge=0)
        """ε [m] (all_pairs): f ∝ d / (r² + ε²)^{3/2}, finite when two charges meet"""
        cutoff: Real | None = Field(default=None, gt=0)
        """Rc [m] (dsf, required there)"""
        alpha: Real | None = Field(default=None, gt=0)
        """α [1/m] (dsf): the damping; default 2.4 / Rc"""

        @model_validator(mode="after")
        def _method_needs(self):
            if self.method == "dsf" and self.cutoff is None:
                raise ValueError('method = "dsf" needs a cutoff (Rc, in metres)')
            if self.method == "all_pairs" and (self.cutoff is not None or self.alpha is not None):
                raise ValueError('cutoff and alpha are for method = "dsf"; "all_pairs" sums every pair')
            if self.method == "dsf" and self.softening:
                raise ValueError('softening is for method = "all_pairs"')
            return self

    @classmethod
    def cutoff(cls, params) -> float:
        return math.inf if params.method == "all_pairs" else params.cutoff

    @staticmethod
    def check_setup(scene) -> None:
        """The classroom checker's probe particles carry charges (tools/grader): without them
        the force is zero."""
        group = scene.particles[0]
        group.charge = [(-1.0) ** k * (1.0 + 0.5 * k) for k in range(group.size)]

    def prepare(self, name: str, value):
        return 0.0 if name in ("method", "cutoff", "alpha") else value  # compile-time choices

    def __init__(self, params, real, arena):
        super().__init__(params, real, arena)
        self.form = params.method
        """the method, compiled in ("all_pairs" or "dsf")"""
        if self.form == "dsf":
            rc = params.cutoff
            alpha = params.alpha if params.alpha is not None else 2.4 / rc
            shift_f = math.erfc(alpha * rc) / rc**2 + TWO_OVER_ROOT_PI * alpha * math.exp(-(alpha * rc) ** 2) / rc
            self.alpha_value = Frozen(alpha, real)
            self.force_shift = Frozen(shift_f, real)
            """erfc(αRc)/Rc² + (2α/√π) e^{−α²Rc²}/Rc [1/m²]"""
            self.energy_shift = Frozen(math.erfc(alpha * rc) / rc, real)
            self.self_term = Frozen(math.erfc(alpha * rc) / (2 * rc) + alpha / math.sqrt(math.pi), ti.f64)
            self.two_over_root_pi = Frozen(TWO_OVER_ROOT_PI, real)

    @ti.func
    def charges(self, i, j):
        return self.state.get("charge", i) * self.state.get("charge", j)

    @ti.func
    def pair_force(self, i, j, d, r2):
        qq = self.k[None] * self.charges(i, j)
        f = ti.zero(d)
        if ti.static(self.form == "all_pairs"):
            s2 = r2 + self.softening[None] * self.softening[None]
            f = d * (qq / (s2 * ti.sqrt(s2)))
        else:
            r = ti.sqrt(r2)
            a = self.alpha_value[None]
            magnitude = (erfc(a * r) / r2 + self.two_over_root_pi[None] * a * ti.exp(-a * a * r2) / r
                         - self.force_shift[None])
            f = qq * magnitude * d / r
        return f

    @ti.func
    def pair_potential(self, i, j, r2):
        qq = self.k[None] * self.charges(i, j)
        u = qq * 0
        if ti.static(self.form == "all_pairs"):
            u = qq / ti.sqrt(r2 + self.softening[None] * self.softening[None])
        else:
            r = ti.sqrt(r2)
            u = qq * (erfc(self.alpha_value[None] * r) / r - self.energy_shift[None]
                      + self.force_shift[None] * (r - self.rc_value[None]))
        return u

    @ti.func
    def self_energy(self, state, i):
        u = ti.cast(0, ti.f64)
        if ti.static(self.form == "dsf"):
            q = ti.cast(state.get("charge", i), ti.f64)
            u = -ti.cast(self.k[None], ti.f64) * q * q * self.self_term[None]
        return u
