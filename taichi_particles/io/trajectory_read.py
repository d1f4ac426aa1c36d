"""Read a trajectory file: .npz (this package's, or a plain one without `frame_keys` holding t and
x, v, alive per frame, as numpy's savez writes it) or HDF5 (.h5 / .hdf5), checked against layout.py.

The format is told by the file's first bytes, not its name. HDF5 frames are read
one at a time on demand, so iterating over a long .h5 keeps memory flat; an .npz
is loaded whole (it is compressed: there is no cheaper way).
"""
from __future__ import annotations

import zipfile
import zlib
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import TrajectoryError
from .header import Header
from .layout import FRAME_REQUIRED, META, layout_problem
from .paths import os_reason


class TrajectoryData:
    """A trajectory of F frames of N particles (see layout.py for the arrays).

    Use as a context manager or call close() (it holds an HDF5 file open).
    """

    def __init__(self, path: Path, t, frame_keys, arrays: dict, static: dict, file=None):
        self.path = path
        self.t = np.asarray(t, dtype=np.float64)
        """times [s], (F,)"""
        self.frame_keys: tuple[str, ...] = tuple(frame_keys)
        """names of the per-frame arrays: x, v, alive, then any extras"""
        self.static: dict[str, np.ndarray] = static
        """arrays stored once: color (N, 3), radius (N,), springs (S, 2), ground (K,), render (0-d str), ..."""
        self._arrays = arrays  # name -> (F, N, ...) numpy array or h5py dataset
        self._file = file

    @property
    def n(self) -> int:
        """particle count N"""
        return int(self._arrays["x"].shape[1])

    def __len__(self) -> int:
        return len(self.t)

    def _read(self, key: str, index):
        try:
            return np.asarray(self._arrays[key][index])
        except OSError as err:
            where = "" if index == () else f" at frame {index}"
            raise TrajectoryError((), f"not a readable trajectory ({key}{where}: {os_reason(err)})",
                             file=str(self.path)) from None

    def frame(self, k: int) -> dict[str, np.ndarray]:
        """Frame k (negative counts from the end): name → (N, ...) array, e.g. x (N, 3) [m]."""
        if not -len(self) <= k < len(self):
            raise IndexError(f"frame {k} of a trajectory with {len(self)} frames")
        k %= len(self)
        return {key: self._read(key, k) for key in self.frame_keys}

    def frame_value(self, key: str, k: int) -> np.ndarray:
        """One per-frame array of frame k, e.g. x (N, 3), without reading the frame's others."""
        return self._read(key, k % len(self))

    def frames(self) -> Iterator[dict[str, np.ndarray]]:
        """The frames in order, each read when it is reached."""
        for k in range(len(self)):
            yield self.frame(k)

    def stacked(self, key: str) -> np.ndarray:
        """All frames of one per-frame array, (F, N, ...); loads it whole."""
        if key not in self.frame_keys:
            raise KeyError(f"{key!r} is not a per-frame array (per-frame: {', '.join(self.frame_keys)})")
        return self._read(key, ())

    def header(self, where: str | None = None) -> Header:
        """The stored-once data (io/header.py), checked: a bad entry is a TrajectoryError naming
        it and the file (`where`, default the path)."""
        first = self.frame(0) if len(self) else {}
        return Header.from_static(self.static, first, self.n, str(self.path) if where is None else where)

    def as_dict(self) -> dict[str, np.ndarray]:
        """Everything loaded, in the dict trajectory.load_trajectory returns: t, the per-frame
        arrays stacked (x (F, N, 3), v, alive (F, N), extras), and the static arrays."""
        return {"t": self.t, **{k: self.stacked(k) for k in self.frame_keys}, **self.static}

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _unreadable(path: Path, why: str) -> TrajectoryError:
    return TrajectoryError((), f"not a readable trajectory ({why})", file=str(path))


def _read_npz(path: Path):
    try:
        with np.load(path, allow_pickle=False) as z:
            entries = {k: z[k] for k in z.files}
    except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as err:
        if "pickle" in str(err):  # object arrays: never loaded (and no hint to load them unsafely)
            raise _unreadable(path, "it holds Python objects, not arrays") from None
        raise _unreadable(path, f"damaged or truncated .npz: {os_reason(err)}") from None
    keys = entries.pop("frame_keys", None)
    keys = [str(k) for k in keys] if keys is not None else [k for k in FRAME_REQUIRED if k in entries]
    t = entries.pop("t", None)
    arrays = {k: entries.pop(k) for k in keys if k in entries}
    return t, keys, arrays, entries, None


def _read_h5(path: Path):
    import h5py

    try:
        f = h5py.File(path, "r", locking=False)
    except OSError as err:
        raise _unreadable(path, f"damaged or truncated HDF5 file: {os_reason(err)}") from None
    try:
        attr = f.attrs.get("frame_keys")
        keys = [str(k) for k in attr] if attr is not None else [k for k in FRAME_REQUIRED if k in f]
        t = f["t"][()] if isinstance(f.get("t"), h5py.Dataset) else None
        arrays, static = {}, {}
        for name, obj in f.items():
            if not isinstance(obj, h5py.Dataset) or name in META:
                continue
            if name in keys:
                arrays[name] = obj
            elif h5py.check_string_dtype(obj.dtype) or obj.dtype.kind == "O":
                value = obj.asstr()[()]
                static[name] = np.asarray(value if isinstance(value, str) else value.tolist(), dtype=str)
            else:
                static[name] = obj[()]
    except (OSError, ValueError, TypeError) as err:
        f.close()
        raise _unreadable(path, f"damaged HDF5 file: {os_reason(err)}") from None
    return t, keys, arrays, static, f


def read_trajectory(path) -> TrajectoryData:
    """Open and check a trajectory file (.npz or HDF5).

    Raises:
        TrajectoryError((), one line, file=str(path)): no such file; not a trajectory
        (an .npy, a text file, a damaged or truncated file); missing arrays; or
        arrays that disagree (x not (F, N, 3), alive not (F, N), t not (F,),
        color / radius not N long, springs not (S, 2) or indices outside 0..N-1).
    """
    import h5py

    path = Path(path)
    if not path.exists():
        raise TrajectoryError((), "no such file", file=str(path))
    if path.is_dir():
        raise TrajectoryError((), "is a folder, not a trajectory file", file=str(path))
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError as err:
        raise TrajectoryError((), f"cannot read it: {os_reason(err)}", file=str(path)) from None
    if head.startswith(b"PK"):
        t, keys, arrays, static, f = _read_npz(path)
    elif h5py.is_hdf5(path):
        t, keys, arrays, static, f = _read_h5(path)
    elif head.startswith(b"\x93NUMPY"):
        raise _unreadable(path, "a single .npy array; a trajectory is an .npz or .h5 file")
    else:
        raise _unreadable(path, "neither an .npz nor an HDF5 file")
    missing = [k for k in keys if k not in arrays]
    problem = f"missing {', '.join(missing)}" if missing else layout_problem(t, arrays, static)
    if problem:
        if f is not None:
            f.close()
        raise _unreadable(path, problem)
    return TrajectoryData(path, t, keys, arrays, static, f)
