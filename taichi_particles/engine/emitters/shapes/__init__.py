"""Where on its shape an emitter places a particle, and the direction it leaves along: one file
per shape (point, sphere, disk, box, cone), each registered by name (base.py tells how to add one)."""
from . import box, cone, disk, point, sphere  # noqa: F401  (each registers its shape)
from .base import EMITTER_SHAPES, EmitterShape, ShapeParams, ShapeValues, basis, in_cone, register_emitter_shape

__all__ = ["EMITTER_SHAPES", "EmitterShape", "ShapeParams", "ShapeValues", "basis", "in_cone",
           "register_emitter_shape"]
