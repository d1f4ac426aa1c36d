"""Recorded frames of a run, and their .npz file format.

Arrays in the file: t (F,) [s]; x, v (F, N, 3) [m], [m/s]; alive (F, N) bool;
and what re-rendering needs: color (N, 3), radius (N,) [m], springs (S, 2),
ground (K,) heights [m] of horizontal floor planes, render (the scene's
[render] table as JSON). Frame 0 is the first recorded state.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Trajectory:
    color: np.ndarray
    radius: np.ndarray
    springs: np.ndarray
    ground: np.ndarray = field(default_factory=lambda: np.zeros(0))
    render: str = "{}"
    t: list = field(default_factory=list)
    frames: list = field(default_factory=list)

    @classmethod
    def start(cls, sim) -> "Trajectory":
        springs = sim.springs.pairs if sim.springs is not None else np.zeros((0, 2), np.int64)
        return cls(sim.arrays["color"].astype(np.float32), sim.arrays["radius"].astype(np.float32), springs,
                   np.asarray(floor_heights(sim.scene)), sim.scene.render.model_dump_json())

    def add(self, t: float, snapshot: dict) -> None:
        self.t.append(t)
        self.frames.append(snapshot)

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

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, t=np.asarray(self.t), x=self.x, v=self.v, alive=self.stacked("alive"),
                            color=self.color, radius=self.radius, springs=self.springs, ground=self.ground,
                            render=np.asarray(self.render))
        return path


def load_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def floor_heights(scene) -> list[float]:
    """Heights of the scene's plane colliders whose normal points up (drawn as floors)."""
    heights = []
    for cls, params in scene.typed_params("colliders"):
        if cls.type_name == "plane" and params.normal[1] > 0.999:
            heights.append(float(params.point[1]))
    return heights
