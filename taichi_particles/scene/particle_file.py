"""`[[particles]] file = "init.npz"`: a particle group's starting state read from a file.

Two kinds of file, both .npz or .h5/.hdf5, told apart by the shape of `x`:

- **initial state**: x (n, 3) [m], and optionally v (n, 3) [m/s], mass (n,) [kg], charge (n,) [C],
  species (n,) strings (or int indices into a species_names list stored beside them);
- **one of this project's trajectories** (x is (F, n, 3)): frame `frame` of it (default the last,
  −1; negative counts from the end), its living particles only, with their velocities and the
  masses, charges and species its header stored, so a run restarts from another run's frame.

Read with numpy and h5py only (the scene layer); the arrays are checked here, so a scene with a
wrong file is one SceneError naming the group's `file` key.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

KEYS = ("x", "v", "mass", "charge", "species")
"""the arrays a group takes from its file"""


def read_arrays(path: Path) -> dict[str, np.ndarray]:
    """Every array of an .npz or HDF5 file at its top level, loaded (a ValueError if unreadable)."""
    if path.is_dir():
        raise ValueError(f"{path}: is a folder, not a file")
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        if path.suffix.lower() in (".h5", ".hdf5"):
            import h5py

            with h5py.File(path, "r") as f:
                return {k: np.asarray(f[k][()]) for k in f if isinstance(f[k], h5py.Dataset)}
        with np.load(path, allow_pickle=False) as f:
            return {k: np.asarray(f[k]) for k in f.files}
    except (OSError, ValueError, EOFError):  # (a text file reads as "pickled data", a damaged one as OSError)
        kind = "HDF5" if path.suffix.lower() in (".h5", ".hdf5") else ".npz"
        raise ValueError(f"{path}: is not a readable {kind} file") from None


def particle_state(path: str | Path, frame: int | None = None) -> dict[str, np.ndarray]:
    """The group's arrays from `path`: x (n, 3), and where the file has them v (n, 3), mass,
    charge (n,) float64 and species (n,) names; a ValueError saying what is wrong otherwise."""
    path = Path(path)
    data = read_arrays(path)
    if "x" not in data:
        raise ValueError(f"{path}: has no array 'x' (positions (n, 3), or a trajectory's (F, n, 3))")
    x = data["x"]
    if x.ndim == 3 and x.shape[-1] == 3:  # a trajectory: one frame's living particles
        frames = x.shape[0]
        k = -1 if frame is None else frame
        if not -frames <= k < frames:
            raise ValueError(f"frame: {frame} is outside the trajectory's {frames} frames")
        alive = data["alive"][k].astype(bool) if "alive" in data else np.ones(x.shape[1], bool)
        out = {"x": x[k][alive]}
        if "v" in data:
            out["v"] = data["v"][k][alive]
        for key in ("mass", "charge", "species"):
            if key in data and data[key].shape == (x.shape[1],):
                out[key] = data[key][alive]
    elif x.ndim == 2 and x.shape[1] == 3:
        if frame is not None:
            raise ValueError(f"frame: {path} holds one state (x is {x.shape}), not a trajectory's frames")
        out = {key: data[key] for key in KEYS if key in data}
    else:
        raise ValueError(f"{path}: x has shape {x.shape}; expected (n, 3) positions or a trajectory's (F, n, 3)")
    n = len(out["x"])
    if n == 0:
        raise ValueError(f"{path}: holds no particles")
    for key, shape in (("x", (n, 3)), ("v", (n, 3)), ("mass", (n,)), ("charge", (n,))):
        if key in out:
            values = out[key]
            if values.shape != shape or values.dtype.kind not in "fiu" or not np.isfinite(values).all():
                raise ValueError(f"{path}: {key} has shape {values.shape} ({values.dtype}); expected {shape} "
                                 "finite numbers")
            out[key] = values.astype(np.float64)
    if "mass" in out and (out["mass"] <= 0).any():
        raise ValueError(f"{path}: mass must be > 0 for every particle")
    if "species" in out:
        out["species"] = species_names_of(out["species"], data, path, n)
    return out


def species_names_of(species: np.ndarray, data: dict, path: Path, n: int) -> np.ndarray:
    """(n,) names of a file's species array: strings as they are, indices through its species_names."""
    if species.shape != (n,):
        raise ValueError(f"{path}: species has shape {species.shape}; expected ({n},)")
    if species.dtype.kind in "iu":
        names = data.get("species_names")
        try:  # a trajectory's header stores them as one JSON string
            names = (json.loads(text(names.item())) if names.ndim == 0 else [text(s) for s in names.tolist()]
                     ) if names is not None else None
        except ValueError:
            names = None
        if not isinstance(names, list) or not names or species.min() < 0 or species.max() >= len(names):
            raise ValueError(f"{path}: species holds indices without a species_names list that covers them")
        return np.asarray([str(s) for s in names])[species]
    if species.dtype.kind in "USO":
        return np.asarray([text(s) for s in species.tolist()])
    raise ValueError(f"{path}: species has dtype {species.dtype}; expected names or indices")


def text(value) -> str:
    """A stored string (h5py gives bytes)."""
    return value.decode() if isinstance(value, bytes) else str(value)
