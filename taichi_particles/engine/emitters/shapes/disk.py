"""disk (radius R, perpendicular to a): offset R √u1 (cos φ e1 + sin φ e2), φ = 2π u2, uniform in
area (the √ undoes the ring's area growing with its radius); direction a."""
import math
from typing import Literal

import taichi as ti
from pydantic import Field

from ....types import Real
from .base import EmitterShape, ShapeParams, register_emitter_shape


@register_emitter_shape("disk")
class Disk(EmitterShape):
    """A disk of `radius` perpendicular to the emitter's direction, uniform in area."""

    class Params(ShapeParams):
        type: Literal["disk"] = Field(description="a disk of `radius`, uniform in area")
        radius: Real = Field(default=0.1, gt=0, description="[m]; the disk is perpendicular to direction")

    @ti.func
    def sample(self, p: ti.template(), real: ti.template(), a, e1, e2, u1, u2, u3):
        phi = 2.0 * math.pi * u2
        return p.scalar("radius") * ti.sqrt(u1) * (ti.cos(phi) * e1 + ti.sin(phi) * e2), a
