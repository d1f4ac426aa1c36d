"""Trajectory files written while the run goes: .npz (in memory, one file at the end)
or .h5 / .hdf5 (HDF5, one frame appended per add(), memory flat).

    with open_writer("out/traj.h5", static) as traj:
        for t, frame in run:              # frame: {"x": (N, 3), "v": (N, 3), "alive": (N,), ...}
            traj.add(t, frame)
    # normal exit or an interruption (KeyboardInterrupt, Interrupted, SimulationBlowUp, ...):
    # closed, a complete file with the frames so far; an OutputError: aborted, nothing left behind

Both write to a hidden temporary file beside the target and rename it into
place at close(), so a failed write never replaces the earlier file. The
layout is in layout.py; HDF5 datasets have the same names as the .npz entries:

    /t              (F,)        float64, chunks (1024,), maxshape (None,)
    /x, /v, /alive  (F, N, ...) one chunk per frame, maxshape (None, N, ...), no compression
    /<extra>        (F, N, ...) likewise, for each per-frame extra (e.g. /color, /age)
    /color, /radius, /springs, /ground, ...   static arrays
    /render         scalar UTF-8 string dataset (JSON)
    attributes of /: format = "taichi_particles.io.trajectory", version = 1,
                     frame_keys = the per-frame dataset names (x, v, alive first)
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .hdf5 import H5Writer
from .interrupt import shielded
from .layout import FRAME_REQUIRED
from .paths import OutputError, atomic_output
from .trajectory_read import TrajectoryData, read_trajectory
from .writer import TrajectoryWriter

__all__ = ["H5Writer", "NpzWriter", "TrajectoryData", "TrajectoryWriter", "open_writer", "read_trajectory"]


class NpzWriter(TrajectoryWriter):
    """Keeps the frames in memory; close() writes one compressed .npz (the layout
    trajectory.Trajectory.save writes, plus per-frame extras and `frame_keys`)."""

    def __init__(self, path, static: dict):
        super().__init__(path, static)
        self._frames: list[tuple[float, dict]] = []

    def add(self, t: float, frame: dict) -> None:
        t, arrays = self._check(t, frame)
        self._frames.append((t, {k: a.copy() for k, a in arrays.items()}))  # one step: safe to interrupt
        self._count = len(self._frames)

    def _arrays(self) -> dict:
        frames = self._frames[: self._count]
        specs = self._specs or self._default_specs()
        out = {"t": np.array([t for t, _ in frames], dtype=np.float64)}
        for k, (shape, dtype) in specs.items():
            out[k] = np.stack([f[k] for _, f in frames]) if frames else np.zeros((0, *shape), dtype)
        out.update(self.static)
        out["frame_keys"] = np.array(self.frame_keys or FRAME_REQUIRED)
        return out

    def close(self) -> Path:
        done = self._closed_path()
        if done:
            return done
        arrays = self._arrays()
        try:
            with shielded(), atomic_output(self.path) as tmp, open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)  # a first signal meanwhile is raised after the rename
        except OutputError:
            self._state = "aborted"
            self._frames = []
            raise
        self._state, self._frames = "closed", []
        return self.path

    def abort(self) -> None:
        if self._state == "open":
            self._state, self._frames = "aborted", []


def open_writer(path, static: dict, **options) -> TrajectoryWriter:
    """A writer for `path`, chosen by its suffix: .npz → NpzWriter, .h5 / .hdf5 → H5Writer
    (`options`: flush_every). Raises ValueError for another suffix, OutputError if the
    HDF5 file cannot be created. Check paths first with check_output(path, "trajectory")."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npz":
        return NpzWriter(path, static)
    if suffix in (".h5", ".hdf5"):
        return H5Writer(path, static, **options)
    raise ValueError(f"cannot write a trajectory to {path}: suffix {suffix!r} is not one of .npz, .h5, .hdf5")
