"""point: every particle starts at the emitter's position (offset 0) and leaves along a."""
import taichi as ti
from pydantic import Field
from typing import Literal

from .base import EmitterShape, ShapeParams, register_emitter_shape


@register_emitter_shape("point")
class Point(EmitterShape):
    """Every particle starts at the emitter's position."""

    class Params(ShapeParams):
        type: Literal["point"] = Field(default="point", description="every particle starts at the emitter's position")

    @ti.func
    def sample(self, p: ti.template(), real: ti.template(), a, e1, e2, u1, u2, u3):
        return ti.Vector.zero(real, 3), a
