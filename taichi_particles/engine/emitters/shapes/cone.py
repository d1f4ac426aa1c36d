"""cone (half-angle α, base radius R): a point on the base disk at fraction ρ = √u1 of R,
leaving along the cone's ray through it, tilted ρα outwards (Unity's cone); with R = 0, a
direction uniform in the solid angle of the cone (base.in_cone)."""
import math
from typing import Literal

import taichi as ti
from pydantic import Field

from ....types import Real
from .base import EmitterShape, ShapeParams, in_cone, register_emitter_shape


@register_emitter_shape("cone")
class Cone(EmitterShape):
    """Rays in a cone of half-angle `angle` about the emitter's direction, from a base disk of `radius`."""

    class Params(ShapeParams):
        type: Literal["cone"] = Field(description="rays in a cone of half-angle `angle` from a base disk of `radius`")
        angle: Real = Field(default=25.0, gt=0, le=90, description="half-angle [degrees] of the cone about direction")
        radius: Real = Field(default=0.0, ge=0, description="[m] of the base disk; 0: a point")

    @ti.func
    def sample(self, p: ti.template(), real: ti.template(), a, e1, e2, u1, u2, u3):
        alpha = p.scalar("angle") * (math.pi / 180.0)
        radius = p.scalar("radius")
        offset = ti.Vector.zero(real, 3)
        direction = a
        if radius > 0:
            rho = ti.sqrt(u1)
            phi = 2.0 * math.pi * u2
            radial = ti.cos(phi) * e1 + ti.sin(phi) * e2
            offset = radius * rho * radial
            tilt = rho * alpha
            direction = ti.cos(tilt) * a + ti.sin(tilt) * radial
        else:
            direction = in_cone(a, e1, e2, alpha, u1, u2)
        return offset, direction
