"""box (half extents h, along the world axes): offset (2u − 1) ∘ h, uniform in volume; direction a."""
from typing import Literal

import taichi as ti
from pydantic import Field, model_validator

from ....types import Vec3
from .base import EmitterShape, ShapeParams, register_emitter_shape


@register_emitter_shape("box")
class Box(EmitterShape):
    """A box of `half_extents` about the emitter's position, uniform in volume."""

    class Params(ShapeParams):
        type: Literal["box"] = Field(description="a box of `half_extents`, uniform in volume")
        half_extents: Vec3 = Field(default=(0.1, 0.1, 0.1), description="[m], along the world axes")

        @model_validator(mode="after")
        def _non_negative(self):
            if min(self.half_extents) < 0:
                raise ValueError(f"half_extents: must be >= 0, got {list(self.half_extents)}")
            return self

    @ti.func
    def sample(self, p: ti.template(), real: ti.template(), a, e1, e2, u1, u2, u3):
        return (2.0 * ti.Vector([u1, u2, u3], dt=real) - 1.0) * p.vector("half_extents"), a
