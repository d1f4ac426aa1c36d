"""`[[fluid]]`: a body of liquid as ordinary particle slots, solved by an SPH method (engine/fluids/).

A block fills a box (`box = [[lo], [hi]]`) or the inside of a closed OBJ surface (`mesh`, with
`center` and `scale` as a soft body's), or starts empty for an emitter that names it
(`[[emitters]] fluid = k`: water poured from a tap), with particles on a cubic grid of `spacing` [m], each
of mass m = ρ₀ spacing³ at the rest `density` ρ₀ [kg/m³] (water by default), so the particles
fill the volume at exactly the rest density. `method` picks the solver: "pbf" (position-based
fluids, Macklin & Müller 2013) or "dfsph" (divergence-free SPH, Bender & Koschier 2015).

Global particle indices: the fluids' slots come after the `[[particles]]` groups and the meshes
(cloths, ropes, soft bodies), each fluid's particles in file order, before the flocks' agents
and the emitters' pools.
"""
from __future__ import annotations

import functools
import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..types import I32_MAX, Color, Int, Real, Vec3
from .strict import Strict

WATER = 1000.0
"""[kg/m³] the default rest density"""
MAX_GRID = 2**31 - 1
"""grid points a fluid may fill (particle indices are 32-bit)"""


class FluidSpec(Strict):
    box: tuple[Vec3, Vec3] | None = Field(default=None, description="[[lo], [hi]] corners [m] of the box to fill")
    mesh: str | None = Field(default=None, description="OBJ file of a closed surface to fill (relative to the "
                                                       "scene file or the repository)")
    center: Vec3 = Field(default=(0.0, 0.0, 0.0), description="mesh: centre of its bounding box [m]")
    scale: Real = Field(default=1.0, gt=0, description="mesh: scale factor about its bounding-box centre")
    spacing: Real = Field(gt=0, description="[m] distance between neighbouring particles at rest (a cubic grid)")
    density: Real = Field(default=WATER, gt=0, description="[kg/m³] rest density ρ₀ (each particle has mass "
                                                           "ρ₀ spacing³)")
    method: Literal["pbf", "dfsph"] = Field(default="pbf", description='"pbf" (position-based fluids: stable at '
                                                                       'large steps) or "dfsph" (divergence-free '
                                                                       'SPH: accurate)')
    viscosity: Real = Field(default=0.01, ge=0, le=1, description="XSPH viscosity c: each step a particle takes "
                                                                  "this share of its neighbours' relative velocity")
    wall_viscosity: Real = Field(default=0.0, ge=0, le=1, description="XSPH against the walls, as if they were "
                                                                      "fluid at rest: 0 lets water slide (free-slip), "
                                                                      "larger holds it back")
    surface_tension: Real = Field(default=0.0, ge=0, description="[N/m per particle pair, Akinci 2013's γ] the "
                                                                 "cohesion that pulls the surface in (0: off)")
    iterations: Int = Field(default=4, ge=1, le=100, description="pbf: Jacobi iterations of the density "
                                                                 "constraint per substep")
    artificial_pressure: Real = Field(default=0.0, ge=0, description="pbf: k of the s_corr repulsion against "
                                                                     "clumping (Macklin & Müller's eq. 13; 0: off, as "
                                                                     "the constraint corrects compression only)")
    vorticity: Real = Field(default=0.0, ge=0, description="pbf: ε of vorticity confinement (0: off)")
    max_error: Real = Field(default=0.001, gt=0, lt=1, description="dfsph: the mean density error |ρ/ρ₀ − 1| "
                                                                  "the pressure solve stops at")
    max_iterations: Int = Field(default=100, ge=1, le=10_000, description="dfsph: pressure iterations per step "
                                                                          "at most")
    velocity: Vec3 = Field(default=(0.0, 0.0, 0.0), description="[m/s] initial velocity")
    color: Color = Field(default=(0.25, 0.5, 0.9), description="RGB in [0, 1] (the surface's tint)")

    @model_validator(mode="after")
    def _consistent(self):
        if self.box is not None and self.mesh is not None:
            raise ValueError('give either box = [[lo], [hi]] or mesh = "file.obj", not both (neither: the fluid '
                             'starts empty and an emitter with fluid = its index fills it)')
        if self.box is not None:
            lo, hi = self.box
            for c in range(3):
                if not lo[c] < hi[c]:
                    raise ValueError(f"box: lo must be below hi along {'xyz'[c]}, got {lo[c]:g} and {hi[c]:g}")
            if self.scale != 1.0:
                raise ValueError("scale: not used by a box (it scales a mesh)")
            cells = self.grid_shape()
            if min(cells) < 1:
                raise ValueError(f"spacing: {self.spacing:g} m is wider than the box along "
                                 f"{'xyz'[cells.index(min(cells))]}: no particle fits")
            if math.prod(cells) > I32_MAX:
                raise ValueError(f"spacing: {self.spacing:g} m puts {math.prod(cells):.3g} particles in the box, more "
                                 f"than 2**31 - 1 (particle indices are 32-bit)")
        return self

    @property
    def mass(self) -> float:
        """[kg] each particle's mass ρ₀ spacing³."""
        return self.density * self.spacing**3

    @property
    def radius(self) -> float:
        """[m] each particle's radius (drawn size, and what colliders keep off their surface): spacing / 2."""
        return 0.5 * self.spacing

    @property
    def support(self) -> float:
        """[m] the SPH kernel's support h = 2 spacing (about 30 neighbours at rest in 3-D)."""
        return 2.0 * self.spacing

    def grid_shape(self) -> list[int]:
        """Grid points per axis of a box fill: ⌊size / spacing⌋ (each a cell's centre)."""
        lo, hi = np.asarray(self.box, dtype=np.float64)
        return [int(math.floor((hi[c] - lo[c]) / self.spacing + 1e-9)) for c in range(3)]

    @property
    def particle_count(self) -> int:
        if self.box is not None:
            return math.prod(self.grid_shape())
        return len(self.positions()) if self.mesh is not None else 0

    def positions(self) -> np.ndarray:
        """(count, 3) [m]: the grid points of the fill (box: centred in it; mesh: those inside the surface)."""
        if self.box is not None:
            return box_fill(tuple(map(tuple, self.box)), self.spacing)
        if self.mesh is None:
            return np.zeros((0, 3))
        return mesh_fill(self.mesh, tuple(self.center), self.scale, self.spacing)


def box_fill(box, spacing: float) -> np.ndarray:
    """Cell centres of a cubic grid of `spacing` inside box = (lo, hi), the grid centred in the box, (n, 3)."""
    lo, hi = np.asarray(box, dtype=np.float64)
    axes = []
    for c in range(3):
        count = int(math.floor((hi[c] - lo[c]) / spacing + 1e-9))
        start = lo[c] + 0.5 * ((hi[c] - lo[c]) - (count - 1) * spacing)
        axes.append(start + spacing * np.arange(count))
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)


@functools.lru_cache(maxsize=8)
def mesh_fill(path: str, center: tuple, scale: float, spacing: float) -> np.ndarray:
    """Grid points of `spacing` inside the closed OBJ surface at `path` (its bounding box centred on
    `center`, scaled by `scale`), (n, 3); ValueError when none fits."""
    import trimesh

    from .builders.obj import load_obj, resolve_mesh_path

    vertices, faces = load_obj(resolve_mesh_path(path))
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    vertices = (vertices - 0.5 * (lo + hi)) * scale + np.asarray(center)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    if np.prod(np.floor((hi - lo) / spacing)) > 5e7:
        raise ValueError(f"spacing: {spacing:g} m would test more than 5e7 grid points inside {path}")
    points = box_fill((lo, hi), spacing)
    inside = trimesh.Trimesh(vertices, faces, process=False).contains(points) if len(points) else np.zeros(0, bool)
    if not inside.any():
        raise ValueError(f"spacing: {spacing:g} m is too coarse for {path}: no grid point falls inside it")
    points = points[inside]
    points.setflags(write=False)
    return points


def fluid_offsets(scene) -> list[int]:
    """The global index of each fluid's first slot (after the groups and the meshes), and one past
    the last fluid's last slot (where the flocks start): len(scene.fluid) + 1 numbers."""
    from .meshes import mesh_specs

    first = sum(g.size for g in scene.particles) + sum(spec.particle_count for _, _, spec in mesh_specs(scene))
    offsets = [first]
    for spec in scene.fluid:
        first += spec.particle_count
        offsets.append(first)
    return offsets
