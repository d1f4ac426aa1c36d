"""Recorded frames of a run, kept in memory (`Simulation.run`).

A frame is {name: array} for the record's frame keys (engine/record.py: x, v, alive,
and colour, radius or age when a pass changes them). `static` is the run's header as a
file stores it (io/header.py `Header.to_static`; layout.py lists its arrays and tables).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Trajectory:
    static: dict
    t: list = field(default_factory=list)
    frames: list = field(default_factory=list)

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
        from . import check_output, open_writer

        check_output(path, "trajectory")  # creates the folder; a bad path is an OutputPathError
        writer = open_writer(path, self.static)
        with writer:
            for t, frame in zip(self.t, self.frames):
                writer.add(t, frame)
        return Path(path)


def load_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """A trajectory file (.npz or .h5) as one dict of arrays (t, x, v, alive, color, ...)."""
    from .trajectory_file import read_trajectory

    return read_trajectory(path).as_dict()


