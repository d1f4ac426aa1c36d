"""What every emitter shape shares: its frame, its parameters' reader, the cone of directions.

An emitter's frame is (a, e1, e2): a = its unit `direction`, e1 and e2 complete a
right-handed orthonormal basis. A shape maps three uniform numbers u1, u2, u3 in [0, 1) to
an offset from the emitter's position [m] and a base direction (unit); the emitter then
tilts that direction at random within `spread` (a cone about it, `in_cone`).

A new shape is one file in this folder and one registration:

    @register_emitter_shape("ring")
    class Ring(EmitterShape):
        class Params(ShapeParams):            # the scene file's keys, validated on load
            radius: Real = Field(default=0.1, gt=0, description="[m]")

        @ti.func
        def sample(self, p: ti.template(), real: ti.template(), a, e1, e2, u1, u2, u3):
            phi = 2.0 * math.pi * u1           # a point on the circle of radius R about a
            return p.scalar("radius") * (ti.cos(phi) * e1 + ti.sin(phi) * e2), a

`p.scalar(name)` and `p.vector(name)` read the shape's parameters (live numbers: `--set`
and `set_param` change them without a recompile). Every function computes in the float
type `real` it is given (the scene's precision): an f32 scene stores f32 positions, and
float32 sines, cosines and roots are cheaper (docs/bench/index.md, bench emitters). Sines of
polar angles are written without cancellation (√((1 − z)(1 + z)), not √(1 − z²)), so f32
directions are good to float32 rounding even near the axis.
"""
import math

import taichi as ti

from .... import registry
from ....registry import EMITTER_SHAPES
from ....scene.emitters import ShapeParams

__all__ = ["EmitterShape", "ShapeParams", "ShapeValues", "register_emitter_shape", "EMITTER_SHAPES", "basis",
           "in_cone"]


@ti.data_oriented
class EmitterShape:
    """Base of the emitter shapes: a `Params` model (its keys) and `sample` (see the module docstring)."""

    class Params(ShapeParams):
        pass

    @ti.func
    def sample(self, p: ti.template(), real: ti.template(), a, e1, e2, u1, u2, u3):
        """(offset [m] (3,), unit direction (3,)) of one particle, in float type `real`."""
        raise NotImplementedError


def register_emitter_shape(name: str):
    """Class decorator: make `cls`, an EmitterShape subclass whose `Params` has `type: Literal[name]`,
    usable as `[[emitters]] shape = { type = name, ... }` (registry.py keeps the table)."""
    return registry.checked(registry.register_emitter_shape(name), f'@register_emitter_shape("{name}")',
                            EmitterShape, "an emitter shape: derive it from EmitterShape")


@ti.data_oriented
class ShapeValues:
    """A shape's live parameters, its emitter's numbers "shape.NAME" (Emitter.val / vec), read in
    float type `real`."""

    def __init__(self, emitter, real):
        self.emitter, self.real = emitter, real

    @ti.func
    def scalar(self, name: ti.template()):
        return ti.cast(self.emitter.val("shape." + name), self.real)

    @ti.func
    def vector(self, name: ti.template()):
        return ti.cast(self.emitter.vec("shape." + name, 0), self.real)


@ti.func
def basis(a, real: ti.template()):
    """Unit vectors e1, e2 with (a, e1, e2) orthonormal, for a unit vector a (float type `real`)."""
    helper = ti.Vector([1.0, 0.0, 0.0], dt=real)
    if ti.abs(a[0]) > 0.9:
        helper = ti.Vector([0.0, 1.0, 0.0], dt=real)
    e1 = a.cross(helper).normalized()
    return e1, a.cross(e1)


@ti.func
def in_cone(a, e1, e2, half_angle, u1, u2):
    """A direction uniform in the solid angle of the cone of `half_angle` [rad] about a:
    cos θ = 1 − d with d = u1 (1 − cos α) = 2 u1 sin²(α/2), φ = 2π u2. sin θ = √(d (2 − d)):
    √(1 − cos²θ) would cancel near the axis (in f32, errors ~1e-5 rad for small θ)."""
    half = ti.sin(0.5 * half_angle)
    d = 2.0 * u1 * half * half  # 1 − cos θ, without cancellation
    cos_t = 1.0 - d
    sin_t = ti.sqrt(ti.max(0.0, d * (2.0 - d)))
    phi = 2.0 * math.pi * u2
    return cos_t * a + sin_t * (ti.cos(phi) * e1 + ti.sin(phi) * e2)
