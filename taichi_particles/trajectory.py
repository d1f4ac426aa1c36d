"""Recorded frames of a run, kept in memory (`Simulation.run`).

A frame is {name: array} for the record's frame keys (record.py: x, v, alive,
and colour, radius or age when a pass changes them). `static` holds what is
stored once: colour (N, 3) and radius (N,) when no pass changes them, topology index
arrays from the n-ary forces (springs (S, 2)), ground (K,) heights [m] of the
floors, render (the scene's [render] table as JSON), colliders (the scene's
[[colliders]] as a JSON list, see scenery.py), scene (the validated scene as JSON) and, for scenes with cloths or
soft bodies, triangles (T, 3) global particle indices (counter-clockwise about the
front / outward normal) with back_color (T, 3), each triangle's back-side colour.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .scene.meshes import mesh_members, mesh_surfaces
from .emitters.emitter import emitters_json
from .scenery import colliders_json


def start_static(sim) -> dict:
    """What a trajectory of `sim` stores once, besides its frames."""
    static = {"springs": np.zeros((0, 2), np.int64)}
    for name in ("color", "radius"):  # stored once unless a pass changes them (then every frame has them)
        if name not in sim.state.frame_keys:
            static[name] = sim.arrays[name].astype(np.float32)
    for force in sim.model.nary:
        static.update(force.topology())
    surfaces = mesh_surfaces(sim.scene)
    if surfaces is not None:  # cloths and soft bodies: triangles (T, 3), back_color (T, 3)
        static["triangles"], static["back_color"] = surfaces
        static["mesh_members"] = mesh_members(sim.scene)  # drawn as the surface, not as balls and lines
    static["ground"] = np.asarray(floor_heights(sim.scene), dtype=np.float64)
    static["render"] = sim.scene.render.model_dump_json()
    static["colliders"] = colliders_json(sim.scene)  # so `render TRAJ` redraws them (scenery.py)
    static["scene"] = sim.scene.model_dump_json()  # the validated scene, so `plot TRAJ energy` rebuilds it (energy.py)
    if sim.emitters:  # how to draw each pool's slots: offset, capacity, blend, streak (JSON)
        static["emitters"] = emitters_json(sim)
    return static


@dataclass
class Trajectory:
    static: dict
    t: list = field(default_factory=list)
    frames: list = field(default_factory=list)

    @classmethod
    def start(cls, sim) -> "Trajectory":
        return cls(start_static(sim))

    def add(self, t: float, frame: dict) -> None:
        self.t.append(t)
        self.frames.append(frame)

    def __len__(self) -> int:
        return len(self.t)

    def stacked(self, key: str) -> np.ndarray:
        return np.stack([f[key] for f in self.frames])

    @property
    def x(self) -> np.ndarray:
        return self.stacked("x")

    @property
    def v(self) -> np.ndarray:
        return self.stacked("v")

    @property
    def color(self) -> np.ndarray:
        """Colours at the start (N, 3)."""
        return self.static["color"] if "color" in self.static else self.frames[0]["color"]

    @property
    def radius(self) -> np.ndarray:
        """Radii at the start (N,)."""
        return self.static["radius"] if "radius" in self.static else self.frames[0]["radius"]

    @property
    def springs(self) -> np.ndarray:
        return self.static["springs"]

    @property
    def ground(self) -> np.ndarray:
        return self.static["ground"]

    def save(self, path: str | Path) -> Path:
        """Write a trajectory file (.npz or .h5, by suffix); returns the path written."""
        from .io import check_output, open_writer

        check_output(path, "trajectory")  # creates the folder; a bad path is a SceneError
        writer = open_writer(path, self.static)
        with writer:
            for t, frame in zip(self.t, self.frames):
                writer.add(t, frame)
        return Path(path)


def load_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """A trajectory file (.npz or .h5) as one dict of arrays (t, x, v, alive, color, ...)."""
    from .io.trajectory_file import read_trajectory

    return read_trajectory(path).as_dict()


def floor_heights(scene) -> list[float]:
    """Heights [m] of the scene's colliders that are horizontal floors (drawn as ground)."""
    heights = [cls.floor_height(params) for cls, params in scene.typed_params("colliders")]
    return [h for h in heights if h is not None]
