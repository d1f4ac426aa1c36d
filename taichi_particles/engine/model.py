"""Model: a scene built for running (build.py), once, as plain data: no Taichi.

`Simulation(model)` makes the fields, the parts and the step from it, so one Model can
start several simulations (`Simulation(scene)` builds one first). The Model's arrays are
read-only: a simulation keeps its own copy of the initial values (`Simulation.arrays`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Model:
    scene: object
    """the validated Scene (its [simulation] settings, [output] and [render] tables)"""
    initial: dict[str, np.ndarray]
    """each record attribute's initial value per slot (record.py), float64 (alive and pinned
    bool): x, v (n, 3), mass, inv_mass, lifespan, death, age (n,), alive (n,), color (n, 3),
    radius (n,), f (n, 3), pinned (n,); slots in the scene's order (build.py)"""
    meshes: list = field(default_factory=list)
    """every cloth, rope and soft body built, with its first slot (scene/meshes.py MeshPart)"""
    surfaces: tuple | None = None
    """(triangles (T, 3) int64 slots, counter-clockwise about the front; back colours (T, 3)
    float32) of the cloths and soft bodies, or None when the scene has neither"""
    springs: dict = field(default_factory=dict)
    """every spring of the scene: pairs (S, 2) int64 slots, ks [N/m], kd [N·s/m], rest [m] (S,) float64"""
    emitter_offsets: list[int] = field(default_factory=list)
    """first slot of each emitter's pool"""
    parts: list = field(default_factory=list)
    """a PartSpec per part (parts.py), in the order the step uses them: the [[forces]] and
    [[colliders]] entries, then the parts the scene implies (build.SCENE_PARTS)"""
    species_names: list[str] = field(default_factory=lambda: ["A"])
    """the scene's species, sorted (a particle's `species` is an index here; build.species_names)"""
    header: object = None
    """what a recording stores once besides its frames (io/header.py Header)"""

    @property
    def n(self) -> int:
        """particle slots"""
        return len(self.initial["x"])
