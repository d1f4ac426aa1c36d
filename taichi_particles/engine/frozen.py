"""Compile-time constants in kernels.

`constant(value, real)` is an exact float constant of the scene's precision
(plain Python floats in a kernel are float32 literals, Taichi's default_fp,
which would round a float64 scene's constants).

`Frozen(value, real)` stands in for a parameter's field with a constant: a run that
nothing will tune (no window, no sweep, no `set_param`) compiles its parameters in
(`Part.freeze`), and the compiler can then fold the values (g's zero components, say) as
it would in a hand-written kernel.
"""
import numpy as np
import taichi as ti
from taichi.lang.expr import make_constant_expr


def constant(value, real):
    """A float (or 3-vector) constant of type `real`, for use inside a @ti.func."""
    if isinstance(value, (tuple, list, np.ndarray)):
        return ti.Vector([make_constant_expr(float(c), real) for c in value])
    return make_constant_expr(float(value), real)


class Frozen:
    """Stands in for a parameter's 0-d field: `self.kd[None]` in a @ti.func reads the constant."""

    def __init__(self, value, real):
        self.value, self.real = value, real

    def __getitem__(self, index):
        return constant(self.value, self.real)
