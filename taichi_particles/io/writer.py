"""What every trajectory writer does: check frames against the first, keep count, and
close (or abort) as a context manager. The formats are in trajectory_file.py (.npz)
and hdf5.py (.h5)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .layout import FRAME_REQUIRED, META, layout_problem
from .paths import OutputError


class TrajectoryWriter:
    """Base of the writers: frame checks, state, and the context-manager rules.

    Args:
        path: the target file.
        static: name → array stored once (color (N, 3), radius (N,), springs (S, 2),
            ground (K,), render: a JSON str, ...).
    """

    def __init__(self, path, static: dict):
        self.path = Path(path)
        reserved = sorted(set(static) & set(META))
        if reserved:
            raise ValueError(f"static data may not be called {', '.join(reserved)} (reserved names)")
        self.static = {k: np.asarray(v) for k, v in static.items()}
        self.frame_keys: tuple[str, ...] = ()
        """the per-frame names, fixed by the first frame (x, v, alive first)"""
        self._specs: dict = {}  # name -> (shape, dtype) of one frame
        self._count = 0
        self._state = "open"  # open | closed | aborted

    @property
    def frames(self) -> int:
        """frames added so far"""
        return self._count

    def _check(self, t: float, frame: dict) -> tuple[float, dict]:
        """The frame as arrays of the first frame's dtypes; ValueError if it does not fit."""
        if self._state != "open":
            raise RuntimeError(f"trajectory writer for {self.path} is {self._state}")
        if not self._specs:
            keys = [*FRAME_REQUIRED, *(k for k in frame if k not in FRAME_REQUIRED)]
            arrays = {k: np.asarray(frame[k]) for k in keys if k in frame}
            both = sorted(set(arrays) & set(self.static))
            if both:
                raise ValueError(f"{', '.join(both)} given both per frame and as static data")
            problem = layout_problem(np.zeros(1), {k: a[None] for k, a in arrays.items()}, self.static)
            if problem:
                raise ValueError(f"first frame for {self.path}: {problem}")
            self._specs = {k: (a.shape, a.dtype) for k, a in arrays.items()}
            self.frame_keys = tuple(keys)
        if set(frame) != set(self._specs):
            raise ValueError(f"frame {self._count} has arrays {sorted(frame)}, the first had {sorted(self._specs)}")
        out = {}
        for k, (shape, dtype) in self._specs.items():
            a = np.asarray(frame[k], dtype=dtype)
            if a.shape != shape:
                raise ValueError(f"frame {self._count}: {k} has shape {a.shape}, the first frame's {shape}")
            out[k] = a
        return float(t), out

    def _default_specs(self) -> dict:
        """Frame arrays for a file closed before any frame: N from the static radius or color."""
        n = next((len(self.static[k]) for k in ("radius", "color") if k in self.static), 0)
        f32 = np.dtype(np.float32)
        return {"x": ((n, 3), f32), "v": ((n, 3), f32), "alive": ((n,), np.dtype(bool))}

    def add(self, t: float, frame: dict) -> None:
        """Append the frame at time t [s]. Raises ValueError (bad frame), OutputError (write failed)."""
        raise NotImplementedError

    def close(self) -> Path:
        """Finish the file with the frames so far and rename it into place (idempotent); the path.
        Raises OutputError (then nothing is left behind and the earlier file is untouched)."""
        raise NotImplementedError

    def abort(self) -> None:
        """Stop and remove the temporary file: nothing is written (idempotent)."""
        raise NotImplementedError

    def _closed_path(self) -> Path | None:
        if self._state == "aborted":
            raise RuntimeError(f"trajectory writer for {self.path} was aborted: nothing was written")
        return self.path if self._state == "closed" else None

    def __enter__(self):
        return self

    def __exit__(self, kind, err, tb):
        """Close on any exit (interruptions too: frames so far are kept), except an
        OutputError, after which the writer aborts."""
        if isinstance(err, OutputError):
            self.abort()
        else:
            self.close()
