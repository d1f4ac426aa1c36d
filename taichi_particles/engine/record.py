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


def initial_values(scene) -> dict[str, np.ndarray]:
    """Each record attribute's initial value per slot, float64 (alive as bool), from the
    scene's particle groups concatenated in file order, then its cloths, ropes and soft
    bodies (scene.meshes.mesh_parts), then the emitters' pools (dead slots): x, v (n, 3), mass, inv_mass, lifespan (n,),
    death (n,: the lifespan, everything being born at t = 0), alive (n,), color (n, 3), radius (n,), and pinned (n,) bool."""
    from ..scene.emitters import as_range
    from ..scene.meshes import mesh_parts

    rng = np.random.default_rng(scene.simulation.seed)
    parts = {k: [] for k in ("x", "v", "mass", "pinned", "lifespan", "alive", "color", "radius")}
    for g in scene.particles:
        n = g.size
        if g.position is not None:
            x = np.asarray(g.position, dtype=np.float64).reshape(n, 3)
        else:
            lo, hi = np.asarray(g.box, dtype=np.float64)
            x = lo + (hi - lo) * rng.random((n, 3))
        pinned = np.zeros(n, dtype=bool)
        pinned[list(g.pinned)] = True
        v = np.broadcast_to(np.asarray(g.velocity, dtype=np.float64), (n, 3)).copy()
        v[pinned] = 0.0
        parts["x"].append(x)
        parts["v"].append(v)
        parts["mass"].append(np.broadcast_to(np.asarray(g.mass, dtype=np.float64), (n,)))
        parts["pinned"].append(pinned)
        parts["lifespan"].append(np.full(n, math.inf if g.lifespan is None else g.lifespan))
        parts["alive"].append(np.full(n, getattr(g, "alive", True), dtype=bool))
        parts["color"].append(np.broadcast_to(np.asarray(g.color, dtype=np.float64), (n, 3)))
        parts["radius"].append(np.full(n, g.radius))
    for mesh in mesh_parts(scene):
        a, n = mesh.arrays, mesh.particle_count
        v = np.broadcast_to(np.asarray(mesh.spec.velocity, dtype=np.float64), (n, 3)).copy()
        v[a["pinned"]] = 0.0
        parts["x"].append(a["positions"])
        parts["v"].append(v)
        parts["mass"].append(a["mass"])
        parts["pinned"].append(a["pinned"])
        parts["lifespan"].append(np.full(n, math.inf))
        parts["alive"].append(np.ones(n, dtype=bool))
        parts["color"].append(np.broadcast_to(np.asarray(mesh.spec.color, dtype=np.float64), (n, 3)))
        parts["radius"].append(np.full(n, mesh.radius))
    for spec in scene.emitters:  # the pools: dead slots, born by the emitters' pass
        n = spec.capacity
        lo = lambda value: as_range(value)[0]  # noqa: E731
        parts["x"].append(np.broadcast_to(np.asarray(spec.position, dtype=np.float64), (n, 3)))
        parts["v"].append(np.zeros((n, 3)))
        parts["mass"].append(np.full(n, lo(spec.mass)))
        parts["pinned"].append(np.zeros(n, dtype=bool))
        parts["lifespan"].append(np.full(n, math.inf))
        parts["alive"].append(np.zeros(n, dtype=bool))
        parts["color"].append(np.broadcast_to(np.asarray(lo(spec.color), dtype=np.float64), (n, 3)))
        parts["radius"].append(np.full(n, lo(spec.size)))
    out = {}
    for key, chunks in parts.items():
        width = RECORD[key].width if key in RECORD else 1
        empty = np.zeros((0, 3) if width == 3 else (0,), dtype=bool if key in ("pinned", "alive") else np.float64)
        out[key] = np.concatenate(chunks) if chunks else empty
    mass = out["mass"]
    out["inv_mass"] = np.where(out["pinned"], 0.0, 1.0 / np.where(mass > 0, mass, 1.0))
    out["age"] = np.zeros(len(mass))
    out["death"] = out["lifespan"].copy()  # born at t = 0: each dies at its lifespan (inf: never)
    out["f"] = np.zeros((len(mass), 3))
    return out
