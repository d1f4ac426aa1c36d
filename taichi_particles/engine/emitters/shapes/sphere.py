"""sphere (radius R): a uniform direction s (z = 1 − 2 u1, φ = 2π u2); the offset is R s on the
surface, R u3^(1/3) s in the volume (uniform in volume); direction a."""
import math
from typing import Literal

import taichi as ti
from pydantic import Field

from ....types import Real
from .base import EmitterShape, ShapeParams, register_emitter_shape


@register_emitter_shape("sphere")
class Sphere(EmitterShape):
    """A ball of `radius` (or its surface), uniform in volume (or area)."""

    class Params(ShapeParams):
        type: Literal["sphere"] = Field(description="a ball of `radius` (or its surface)")
        radius: Real = Field(default=0.1, gt=0, description="[m]")
        surface: bool = Field(default=False, description="emit from the surface instead of the volume")

    @ti.func
    def sample(self, p: ti.template(), real: ti.template(), a, e1, e2, u1, u2, u3):
        phi = 2.0 * math.pi * u2
        z = 1.0 - 2.0 * u1
        s = 2.0 * ti.sqrt(ti.max(0.0, u1 * (1.0 - u1)))  # √(1 − z²) = √((1 − z)(1 + z)), no cancellation
        unit = ti.Vector([s * ti.cos(phi), s * ti.sin(phi), z], dt=real)
        r = p.scalar("radius")
        if p.scalar("surface") == 0:
            r *= ti.pow(u3, 1.0 / 3.0)
        return r * unit, a
