"""Scene entries that build meshes: `[[cloth]]`, `[[rope]]` and `[[soft_body]]`.

Each model validates its keys and knows its particle count without building
anything (`particle_count`; a mesh file is tetrahedralised once and cached);
`build()` returns its particles, springs and triangles as numpy arrays from the
builders in `builders/`; the build stage (engine/build.py) expands every entry once
(`mesh_parts`) and hands the arrays to the initial values, the springs, strain
limiting and the recording header.

Global particle indices: the `[[particles]]` groups first (file order), then
every `[[cloth]]`, every `[[rope]]`, every `[[soft_body]]`, each in file order.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, ClassVar, Literal, Union

import numpy as np
from pydantic import Discriminator, Field, Tag, model_validator

from ..types import I32_MAX, Color, Int, NonNegative, Real, Vec3
from .builders import cloth as cloth_mesh
from .builders import obj
from .builders import rope as rope_mesh
from .builders import soft_body as soft_mesh
from .strict import Strict

MESH_KEYS = ("cloth", "rope", "soft_body")
"""the Scene's mesh lists, in the order of their global particle indices"""


class SpringFamily(Strict):
    """One family of damped springs: f = −[k_s (L − r) + k_d (Δv·d)] d."""

    ks: NonNegative = Field(description="stiffness [N/m], ≥ 0")
    kd: NonNegative = Field(default=0.0, description="damping [N·s/m], ≥ 0")

    def pair(self) -> tuple[float, float]:
        return (self.ks, self.kd)


def _spring(family: SpringFamily | None):
    return None if family is None else family.pair()


def _darker(color) -> tuple[float, float, float]:
    return tuple(0.6 * c for c in color)


def _pins(names: type):
    """`pinned`: a name (one of the Literal `names`) or a list of indices; the error is the
    branch the input's type picks (a string → the names, anything else → a list)."""
    return Annotated[Union[Annotated[names, Tag("name")], Annotated[list[Int], Tag("indices")]],
                     Discriminator(lambda v: "name" if isinstance(v, str) else "indices")]


def _cloth_pins(names: type):
    """A cloth's `pinned`: a name, a list of flat indices j·nx + i, or a list of grid cells [i, j]."""
    def branch(v):
        if isinstance(v, str):
            return "name"
        return "cells" if isinstance(v, (list, tuple)) and v and isinstance(v[0], (list, tuple)) else "indices"

    return Annotated[Union[Annotated[names, Tag("name")], Annotated[list[Int], Tag("indices")],
                           Annotated[list[tuple[Int, Int]], Tag("cells")]], Discriminator(branch)]


def _check_pins(pinned, n: int) -> None:
    if isinstance(pinned, str):
        return
    for k in pinned:
        if not 0 <= k < n:
            raise ValueError(f"pinned: index {k} out of range for {n} particles")


class MeshSpec(Strict):
    """What the scene asks of every mesh entry: its particle count and its extent."""

    @property
    def particle_count(self) -> int:
        raise NotImplementedError

    def size_estimate(self) -> float:
        """The particle count, cheap for any size (exact here; see SoftBodySpec)."""
        return float(self.particle_count)

    def link_estimate(self) -> float:
        """About how many springs and strain-limited edges the build makes, cheap for any size
        (the memory check, engine/memory.py, counts them before anything is built)."""
        raise NotImplementedError

    def corners(self) -> np.ndarray:
        """(k, 3) points [m] whose bounding box holds every particle."""
        raise NotImplementedError


class ClothSpec(MeshSpec):
    resolution: tuple[Int, Int] = Field(description="[nx, ny] particles per row and column, each ≥ 2")
    spacing: Real = Field(gt=0, description="distance between neighbours [m]")
    origin: Vec3 = Field(default=(0.0, 0.0, 0.0), description="position of particle (0, 0) [m]")
    plane: Literal["xy", "xz"] = Field(default="xy", description='"xy": hanging, row 0 on top; "xz": lying flat')
    mass: Real = Field(default=1.0, gt=0, description="[kg] per particle")
    stretch: SpringFamily | None = Field(default=None, description="structural springs (i, j)–(i±1, j), (i, j±1)")
    shear: SpringFamily | None = Field(default=None, description="springs along both diagonals of each cell")
    bend: SpringFamily | None = Field(default=None, description="springs (i, j)–(i±2, j), (i, j±2)")
    pinned: _cloth_pins(Literal["top_corners", "top_edge", "corners", "none"]) = Field(
        default="none", description="top_corners | top_edge | corners | none (\"top\": row j = 0, the highest "
                                    "in xy, at origin z in xz), grid cells [[i, j], ...], or indices j·nx + i")
    color: Color = Field(default=(0.85, 0.3, 0.25), description="RGB in [0, 1] of the front side")
    back_color: Color | None = Field(default=None, description="colour of the back side; default 0.6 × color")
    radius: Real = Field(default=0.01, gt=0, description="drawing radius [m]")
    velocity: Vec3 = Field(default=(0.0, 0.0, 0.0), description="initial velocity [m/s]")
    max_stretch: Real | None = Field(default=None, gt=1, le=10, description="strain limit τ (Provot 1995): "
                                                                           "stretch and shear edges stay ≤ τ × rest")

    @model_validator(mode="after")
    def _consistent(self):
        nx, ny = self.resolution
        if nx < 2 or ny < 2:
            raise ValueError(f"resolution: each of nx, ny must be at least 2, got {list(self.resolution)}")
        if isinstance(self.pinned, list) and self.pinned and isinstance(self.pinned[0], tuple):
            for i, j in self.pinned:
                if not (0 <= i < nx and 0 <= j < ny):
                    raise ValueError(f"pinned: cell [{i}, {j}] is outside the {nx} × {ny} grid (i < {nx}, j < {ny})")
        elif nx * ny <= I32_MAX:  # larger: the scene's size check names it
            _check_pins(self.pinned, self.particle_count)
        return self

    @property
    def particle_count(self) -> int:
        return self.resolution[0] * self.resolution[1]

    size_key: ClassVar[str] = "resolution"
    """the key that sets the particle count (named by the too-many-particles error)"""

    def link_estimate(self) -> float:
        """Every family's pairs (grid_pairs makes all three) and the strain-limit edges: about 10 n."""
        nx, ny = (float(r) for r in self.resolution)
        structural, shear, bend = (nx - 1) * ny + nx * (ny - 1), 2 * (nx - 1) * (ny - 1), (nx - 2) * ny + nx * (ny - 2)
        return 2 * (structural + shear) + bend

    def corners(self) -> np.ndarray:
        """(4, 3) corners [m]: the grid is affine, so its extremes are among them."""
        unit = cloth_mesh.grid_positions(2, 2, 1.0, (0.0, 0.0, 0.0), self.plane)  # corners of a unit square
        extent = np.array([self.resolution[0] - 1, self.resolution[1] - 1, self.resolution[1] - 1]) * self.spacing
        return np.asarray(self.origin) + unit * extent

    def build(self) -> dict:
        out = cloth_mesh.cloth_arrays(self.resolution, self.spacing, self.origin, self.plane, self.mass,
                                      _spring(self.stretch), _spring(self.shear), _spring(self.bend), self.pinned)
        if self.max_stretch is None:
            out["limit_pairs"], out["limit_rest"] = np.zeros((0, 2), np.int64), np.zeros(0)
        return out


class RopeSpec(MeshSpec):
    start: Vec3 = Field(description="first particle [m]")
    end: Vec3 = Field(description="last particle [m]")
    segments: Int = Field(ge=1, description="springs along the rope; segments + 1 particles")
    length: Real | None = Field(default=None, gt=0, description="rest length [m]; default |end − start|; longer hangs slack")
    mass: Real = Field(default=1.0, gt=0, description="[kg] per particle")
    stretch: SpringFamily | None = Field(default=None, description="springs (i, i+1), rest length / segments")
    bend: SpringFamily | None = Field(default=None, description="springs (i, i+2), rest 2 × length / segments")
    pinned: Literal["start", "end", "both", "none"] = Field(default="start", description="which ends never move")
    color: Color = Field(default=(0.75, 0.6, 0.4), description="RGB in [0, 1]")
    radius: Real = Field(default=0.01, gt=0, description="drawing radius [m]")
    velocity: Vec3 = Field(default=(0.0, 0.0, 0.0), description="initial velocity [m/s]")

    @model_validator(mode="after")
    def _consistent(self):
        if self.start == self.end:
            raise ValueError("end: must differ from start")
        return self

    @property
    def particle_count(self) -> int:
        return self.segments + 1

    size_key: ClassVar[str] = "segments"

    def link_estimate(self) -> float:
        return 2.0 * self.segments - 1  # stretch and bend pairs (both made)

    def corners(self) -> np.ndarray:
        """Points [m] whose bounding box holds the rope (its ends and its arc's extremes)."""
        return rope_mesh.rope_extremes(self.start, self.end, self.segments, self.length)

    def build(self) -> dict:
        out = rope_mesh.rope_arrays(self.start, self.end, self.segments, self.length, self.mass,
                                    _spring(self.stretch), _spring(self.bend), self.pinned)
        out["triangles"] = np.zeros((0, 3), np.int64)
        return out


class SoftBodySpec(MeshSpec):
    shape: Literal["box", "sphere"] | None = Field(default=None, description="a lattice filling a box or a sphere")
    mesh: str | None = Field(default=None, description="OBJ file of a closed surface, relative to the scene file or the repository")
    center: Vec3 = Field(default=(0.0, 0.0, 0.0), description="centre of the box, sphere or mesh bounding box [m]")
    size: Vec3 | None = Field(default=None, description='box: edge lengths [m]')
    radius: Real | None = Field(default=None, gt=0, description='sphere: radius [m]')
    spacing: Real | None = Field(default=None, gt=0, description="box, sphere: lattice spacing [m]")
    scale: Real = Field(default=1.0, gt=0, description="mesh: scale factor about its bounding-box centre")
    max_volume: Real | None = Field(default=None, gt=0, description="mesh: largest tetrahedron [m³] (TetGen refines)")
    stiffness: SpringFamily = Field(description="springs along the lattice neighbours / tetrahedron edges")
    mass: Real | None = Field(default=None, gt=0, description="[kg] per particle (default 1)")
    total_mass: Real | None = Field(default=None, gt=0, description="[kg] for the whole body, lumped by volume")
    pinned: _pins(Literal["none", "top"]) = Field(default="none", description='"top": the highest particles; or indices')
    color: Color = Field(default=(0.35, 0.7, 0.45), description="RGB in [0, 1] outside (back_color inside)")
    back_color: Color | None = Field(default=None, description="colour of the inside; default 0.6 × color")
    particle_radius: Real = Field(default=0.01, gt=0, description="drawing radius of each particle [m]")
    velocity: Vec3 = Field(default=(0.0, 0.0, 0.0), description="initial velocity [m/s]")

    @model_validator(mode="after")
    def _consistent(self):
        if (self.shape is None) == (self.mesh is None):
            raise ValueError('give either shape = "box" | "sphere" (a lattice) or mesh = "file.obj"')
        wanted = {"box": ("size", "spacing"), "sphere": ("radius", "spacing"), None: ()}[self.shape]
        unused = {"box": ("radius", "max_volume"), "sphere": ("size", "max_volume"),
                  None: ("size", "radius", "spacing")}[self.shape]
        what = f'shape = "{self.shape}"' if self.shape else "a mesh"
        for key in wanted:
            if getattr(self, key) is None:
                raise ValueError(f"{key}: required for {what}")
        for key in unused:
            if getattr(self, key) is not None:
                raise ValueError(f"{key}: not used by {what}")
        if self.mesh is None and self.scale != 1.0:
            raise ValueError(f"scale: not used by {what} (it scales a mesh)")
        if self.size is not None and min(self.size) <= 0:
            raise ValueError(f"size: edge lengths must be > 0, got {list(self.size)}")
        if self.mass is not None and self.total_mass is not None:
            raise ValueError("total_mass: give mass (per particle) or total_mass, not both")
        if self.shape == "box" and min(self.size) < self.spacing:
            raise ValueError(f"size: each edge must be at least spacing = {self.spacing:g} m "
                             f"(two lattice points per axis), got {list(self.size)}")
        if self.shape == "sphere" and self.radius < math.sqrt(3) * self.spacing:
            raise ValueError(f"radius: must be at least √3 × spacing = {math.sqrt(3) * self.spacing:.4g} m "
                             "so that a lattice cube fits inside; use a smaller spacing")
        if self.mesh is not None:
            obj.resolve_mesh_path(self.mesh)  # a missing file is an error here, not at the run
        if self.size_estimate() <= 2 * I32_MAX and not isinstance(self.pinned, str):
            _check_pins(self.pinned, self.particle_count)
        return self

    def size_estimate(self) -> float:
        """The particle count for any size without counting: exact for a box or a mesh, the
        volume (4/3)π(r/spacing)³ for a sphere (within a few % once it is large)."""
        if self.shape == "box":
            return float(np.prod([math.floor(s / self.spacing * (1 + soft_mesh.TIGHT)) + 1.0 for s in self.size]))
        if self.shape == "sphere":
            return 4 / 3 * math.pi * (self.radius / self.spacing) ** 3
        return float(self.particle_count)

    @property
    def particle_count(self) -> int:
        if self.shape == "box":
            return int(np.prod(soft_mesh.box_lattice_shape(self.size, self.spacing)))
        if self.shape == "sphere":
            return soft_mesh.sphere_lattice_count(self.radius, self.spacing)
        return len(np.unique(self._tets()[1]))

    @property
    def size_key(self) -> str:
        return "spacing" if self.shape is not None else "max_volume"

    def link_estimate(self) -> float:
        """A lattice: at most 13 springs per point (the 26-neighbourhood); a mesh: its edges,
        about points + tetrahedra (Euler), from the tetrahedralisation already made."""
        if self.shape is not None:
            return 13 * self.size_estimate()
        points, tets = self._tets()
        return float(len(points) + len(tets))

    def _tets(self):
        return obj.mesh_tets(self.mesh, self.center, self.scale, self.max_volume)

    def corners(self) -> np.ndarray:
        c = np.asarray(self.center, dtype=np.float64)
        if self.shape == "box":
            return np.stack([c - np.asarray(self.size) / 2, c + np.asarray(self.size) / 2])
        if self.shape == "sphere":
            return np.stack([c - self.radius, c + self.radius])
        points = self._tets()[0]
        return np.stack([points.min(axis=0), points.max(axis=0)])

    def build(self) -> dict:
        if self.mesh is not None:
            out = soft_mesh.tet_body(*self._tets())
        else:
            out = soft_mesh.lattice_body(self.shape, self.center, self.spacing, self.size, self.radius)
        x = out["positions"]
        n = len(x)
        if self.total_mass is not None:
            volume = soft_mesh.lumped_volumes(x, out["tets"])
            out["mass"] = self.total_mass * volume / volume.sum()
        else:
            out["mass"] = np.full(n, 1.0 if self.mass is None else self.mass)
        pinned = np.zeros(n, dtype=bool)
        if self.pinned == "top":
            pinned[x[:, 1] >= x[:, 1].max() - 1e-9 * max(1.0, float(np.ptp(x)))] = True
        elif not isinstance(self.pinned, str):
            pinned[list(self.pinned)] = True
        out["pinned"] = pinned
        s = len(out["pairs"])
        out["ks"], out["kd"] = np.full(s, self.stiffness.ks), np.full(s, self.stiffness.kd)
        out["rest"] = np.linalg.norm(x[out["pairs"][:, 0]] - x[out["pairs"][:, 1]], axis=1)
        return out

    @property
    def draw_radius(self) -> float:
        return self.particle_radius


@dataclass
class MeshPart:
    """One mesh entry, built, with its place in the global index layout."""

    key: str
    """"cloth", "rope" or "soft_body" """
    index: int
    """position in its list"""
    offset: int
    """global index of its first particle"""
    spec: object
    arrays: dict
    """positions (n, 3), mass (n,), pinned (n,), pairs (S, 2), ks, kd, rest (S,), triangles (T, 3) in
    local indices; for cloth also limit_pairs (L, 2) and limit_rest (L,)"""

    @property
    def particle_count(self) -> int:
        return len(self.arrays["positions"])

    @property
    def radius(self) -> float:
        return getattr(self.spec, "draw_radius", getattr(self.spec, "radius", 0.01))

    @property
    def back_color(self) -> tuple:
        back = getattr(self.spec, "back_color", None)
        return _darker(self.spec.color) if back is None else back


def mesh_specs(scene):
    """(key, index, spec) of every mesh entry, in global index order."""
    for key in MESH_KEYS:
        for k, spec in enumerate(getattr(scene, key)):
            yield key, k, spec


def mesh_parts(scene) -> list[MeshPart]:
    """Every mesh entry of the scene built, with its global offset (after the particle groups);
    their arrays are read-only. The build stage (engine/build.py) calls this once per scene."""
    offset, parts = sum(g.size for g in scene.particles), []
    for name, k, spec in mesh_specs(scene):
        arrays = spec.build()
        for a in arrays.values():
            a.setflags(write=False)
        part = MeshPart(name, k, offset, spec, arrays)
        parts.append(part)
        offset += part.particle_count
    return parts


def mesh_members(parts: list[MeshPart], n: int) -> np.ndarray | None:
    """(n,) bool: the particles of the cloths and soft bodies among `parts` (what renders as a
    surface, interior particles included), or None when there are none."""
    surfaced = [part for part in parts if part.key in ("cloth", "soft_body")]
    if not surfaced:
        return None
    members = np.zeros(n, bool)
    for part in surfaced:
        members[part.offset:part.offset + part.particle_count] = True
    return members


def mesh_surfaces(parts: list[MeshPart]) -> tuple[np.ndarray, np.ndarray] | None:
    """(triangles (T, 3) int64 global particle indices, counter-clockwise about the front /
    outward normal; back_color (T, 3) float32, the back side's colour of each triangle) of
    the cloths and soft bodies among `parts`, or None when there are none (ropes have no surface)."""
    if not any(part.key in ("cloth", "soft_body") for part in parts):
        return None
    triangles, back = [np.zeros((0, 3), np.int64)], [np.zeros((0, 3), np.float32)]
    for part in parts:
        local = part.arrays["triangles"]
        triangles.append(local + part.offset)
        back.append(np.tile(np.asarray(part.back_color, dtype=np.float32), (len(local), 1)))
    return np.concatenate(triangles), np.concatenate(back)
