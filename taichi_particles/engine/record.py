"""The particle record, declared once.

Every per-particle attribute is declared here (name, components, dtype,
default, whether recorded frames carry it). `State` allocates storage from
this table, the recorded frame and the trajectory file take their keys from
it, and the renderer reads colour and radius from frames or from the
trajectory's start by the same names. A per-effect attribute (temperature,
say) is one more `declare(...)` line in the module that uses it.

Storage is decided per scene (see `State`): an attribute that some pass
writes, or whose initial values differ between slots, is a Taichi field; one
that is the same in every slot and never written is a compile-time constant,
so a scene that does not use it pays nothing for it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import taichi as ti

REAL = "real"  # the scene's float type (f32 or f64)


@dataclass(frozen=True)
class Attribute:
    name: str
    width: int
    """components: 1 (scalar) or 3 (vector)"""
    dtype: str
    """"real" (the scene's precision), "f32", "f64" or "i8" """
    default: float | tuple
    recorded: str
    """"always": in every recorded frame; "changed": in every frame when some pass writes it,
    else once at the start; "never": not recorded"""
    doc: str


RECORD: dict[str, Attribute] = {}


def declare(name: str, width: int, dtype: str, default, recorded: str, doc: str) -> Attribute:
    """Add an attribute to the particle record (once per name)."""
    if name in RECORD:
        raise ValueError(f"particle attribute {name!r} is already declared")
    RECORD[name] = Attribute(name, width, dtype, default, recorded, doc)
    return RECORD[name]


declare("x", 3, REAL, (0.0, 0.0, 0.0), "always", "position [m]")
declare("v", 3, REAL, (0.0, 0.0, 0.0), "always", "velocity [m/s]")
declare("f", 3, REAL, (0.0, 0.0, 0.0), "never", "accumulator of n-ary forces [N]; consumed by each stage")
declare("mass", 1, REAL, 1.0, "never", "mass [kg]")
declare("inv_mass", 1, REAL, 1.0, "never", "1/mass [1/kg]; 0 for pinned particles")
declare("age", 1, REAL, 0.0, "changed", "time since birth [s]; computed when a frame is taken (aging.py)")
declare("lifespan", 1, REAL, math.inf, "never", "age at which the particle dies [s]; inf: never")
declare("death", 1, "f64", math.inf, "never", "time [s] at which the particle dies: birth time + lifespan, "
                                              "float64 whatever the scene's precision; inf: never")
declare("alive", 1, "i8", 1, "always", "1 while the slot holds a living particle, 0 for a dead slot")
declare("color", 3, "f32", (0.9, 0.9, 0.9), "changed", "RGB in [0, 1]")
declare("radius", 1, "f32", 0.02, "changed", "radius [m]: drawn, and kept from collider surfaces")
declare("opacity", 1, "f32", 1.0, "changed", "opacity (alpha blending) or intensity (additive) in [0, 1]")
declare("temperature", 1, REAL, 0.0, "changed", "temperature [K] (fire, smoke): buoyancy and colour read it")
declare("charge", 1, REAL, 0.0, "never", "electric charge q [C] (coulomb reads it)")
declare("species", 1, "i8", 0, "never", "species: an index into the scene's species names (build.species_names)")
declare("image", 3, "f32", (0.0, 0.0, 0.0), "changed", "periodic images crossed per axis (passes/periodic.py): "
                                                     "x + image · L is the unwrapped position [m]; whole numbers")


def taichi_type(attribute: Attribute, real):
    return {REAL: real, "f32": ti.f32, "f64": ti.f64, "i8": ti.i8}[attribute.dtype]


def numpy_dtype(real) -> type:
    """The numpy float type of a Taichi float type (f32 or f64)."""
    return np.float64 if real == ti.f64 else np.float32


def field_dtype(attribute: Attribute, real) -> type:
    """The numpy dtype of this attribute's field."""
    return {REAL: numpy_dtype(real), "f32": np.float32, "f64": np.float64, "i8": np.int8}[attribute.dtype]


def storage_dtype(attribute: Attribute, real) -> type:
    """The numpy dtype a frame or trajectory stores this attribute in (alive as bool)."""
    return np.bool_ if attribute.name == "alive" else field_dtype(attribute, real)


def bytes_per_slot(real, names) -> int:
    """Field bytes per particle slot for the attributes `names`."""
    return sum(RECORD[n].width * np.dtype(field_dtype(RECORD[n], real)).itemsize for n in names)


