"""Validated number types shared by the scene schema and the force/collider `Params`.

This module imports nothing from the package, so `scene/schema.py`, `params.py`,
the forces and the colliders can all use it without import cycles.

Pydantic's lax mode would turn `"0.001"` or `true` into a number; these types
refuse both (an int is still a fine float). TOML and JSON arrays arrive as
lists, so the vector types accept lists and tuples alike.
"""
from __future__ import annotations

import math
from typing import Annotated, Union

import numpy as np
from pydantic import AfterValidator, BeforeValidator, Discriminator, Field, Tag

F32_MAX = float(np.finfo(np.float32).max)
"""largest finite float32, ≈ 3.4e38"""
F32_TINY = float(np.finfo(np.float32).tiny)
"""smallest normal float32, ≈ 1.18e-38"""
F64_MAX = float(np.finfo(np.float64).max)
"""largest finite float64, ≈ 1.8e308"""
F64_TINY = float(np.finfo(np.float64).tiny)
"""smallest normal float64, ≈ 2.2e-308"""
FLOAT_MAX = {"f32": F32_MAX, "f64": F64_MAX}
"""largest finite float of each scene precision"""
FLOAT_TINY = {"f32": F32_TINY, "f64": F64_TINY}
"""smallest normal float of each scene precision"""
I32_MAX = 2**31 - 1
"""largest particle count: kernels index particles with 32-bit integers"""


def check_number(value, where: str = ""):
    """Raise ValueError for a string or a boolean given where a number is expected."""
    if isinstance(value, (bool, str)):
        kind = "a boolean" if isinstance(value, bool) else "the string"
        prefix = f"{where}: " if where else ""
        raise ValueError(f"{prefix}expected a valid number, got {kind} {value!r}")
    return value


Real = Annotated[float, BeforeValidator(check_number)]
"""a float; ints are accepted, strings and booleans are not"""
Int = Annotated[int, BeforeValidator(check_number)]
"""an int; strings and booleans are not accepted"""
NonNegative = Annotated[float, BeforeValidator(check_number), Field(ge=0)]
"""a float ≥ 0"""


def _three_numbers(value):
    if isinstance(value, (list, tuple)):
        if len(value) != 3:
            raise ValueError(f"must be a 3-vector [x, y, z], got {len(value)} components")
        for i, c in enumerate(value):
            check_number(c, f"component {i}")
    return value


Vec3 = Annotated[tuple[float, float, float], BeforeValidator(_three_numbers)]
"""a 3-vector [x, y, z] of floats (a list or a tuple)"""


def _unit_interval(rgb: tuple) -> tuple:
    if not all(0.0 <= c <= 1.0 for c in rgb):
        raise ValueError(f"colour components must be in [0, 1], got {list(rgb)}")
    return rgb


Color = Annotated[Vec3, AfterValidator(_unit_interval)]
"""RGB, each component in [0, 1]"""


def one_or_list(item, is_list=lambda v: isinstance(v, list)):
    """`item`, or a list of `item`s (one per particle, pair, ...).

    A plain union would try both and report the wrong one's error; the
    discriminator picks by the shape of the input, so errors match what was given.
    """
    return Annotated[
        Union[Annotated[item, Tag("one")], Annotated[list[item], Tag("list")]],
        Discriminator(lambda v: "list" if is_list(v) else "one"),
    ]


def _is_vector_list(value) -> bool:
    return isinstance(value, (list, tuple)) and len(value) > 0 and isinstance(value[0], (list, tuple))


OneOrListReal = one_or_list(Real)
"""one float for all, or one per item"""
OneOrListNonNegative = one_or_list(NonNegative)
"""one float ≥ 0 for all, or one per item"""
OneOrListVec3 = one_or_list(Vec3, _is_vector_list)
"""one 3-vector for all, or one per item"""


def norm(v) -> float:
    """Euclidean length of a 3-vector."""
    return math.sqrt(sum(c * c for c in v))
