"""The streamed HDF5 trajectory writer (layout in trajectory_file.py).

HDF5 sees the disk only through `_GuardedFile`, handed to h5py's file-object
driver: HDF5 2.0 can crash the process (a segmentation fault in H5Fflush) once
one of its writes has failed, as on a full disk. The guard keeps the first
OSError and drops later writes, so HDF5 never fails; the writer checks the
guard after each call into h5py, then throws the file away and raises
OutputError. Signals are held back (shielded(strict=True)) during those
calls, so no KeyboardInterrupt or Interrupted is raised inside the driver's
callbacks either: it comes once the frame is written.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .interrupt import shielded
from .layout import FRAME_REQUIRED
from .paths import PendingOutput, output_error
from .writer import TrajectoryWriter

FORMAT = "taichi_particles.io.trajectory"
"""the root attribute `format` of the file"""
VERSION = 1


def _open_bytes(path: Path):
    """The temporary file's bytes (a seam for tests that fill the disk)."""
    return open(path, "x+b")


class _GuardedFile:
    """A file for h5py's fileobj driver whose write failures HDF5 never sees.

    `error`: the first OSError of a write, truncate or flush (later ones are
    dropped); `drop`: set to discard all writes (the file is being thrown away).
    """

    def __init__(self, raw):
        self._raw = raw
        self.error: OSError | None = None
        self.drop = False

    def _guard(self, op, *args):
        if self.error is None and not self.drop:
            try:
                op(*args)
            except OSError as err:
                self.error = err

    def write(self, data) -> int:
        self._guard(self._raw.write, data)
        return memoryview(data).nbytes

    def truncate(self, size=None) -> int:
        self._guard(self._raw.truncate, size)
        return size

    def flush(self) -> None:
        self._guard(self._raw.flush)

    def seek(self, pos, whence=0) -> int:
        return self._raw.seek(pos, whence)

    def tell(self) -> int:
        return self._raw.tell()

    def readinto(self, buf) -> int:
        return self._raw.readinto(buf)

    def read(self, size=-1) -> bytes:
        return self._raw.read(size)

    def close(self) -> None:
        if self._raw.closed:
            return
        self.flush()
        try:
            self._raw.close()  # closes the descriptor even if its last flush fails
        except OSError as err:
            self.error = self.error or err


class H5Writer(TrajectoryWriter):
    """Streams frames into an HDF5 file at a temporary name; memory stays one frame.

    Args:
        path: the target (.h5 or .hdf5), replaced at close().
        static: name → array stored once (str values become string datasets).
        flush_every: flush HDF5's buffers to the OS every this many frames.

    Raises OutputError (from the constructor, add or close) when the disk fails.
    """

    def __init__(self, path, static: dict, flush_every: int = 1):
        import h5py

        super().__init__(path, static)
        self.flush_every = max(1, int(flush_every))
        self._pending = PendingOutput(self.path)
        self._io = self._file = None
        with shielded(strict=True):
            try:
                self._io = _GuardedFile(_open_bytes(self._pending.tmp))
                f = self._file = h5py.File(self._io, "w")
                f.attrs["format"] = FORMAT
                f.attrs["version"] = VERSION
                for k, a in self.static.items():
                    if a.dtype.kind in "USO":
                        f.create_dataset(k, data=a.astype(str).tolist() if a.ndim else str(a),
                                         dtype=h5py.string_dtype())
                    else:
                        f.create_dataset(k, data=a)
                f.create_dataset("t", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,))
                f.flush()
            except OSError as err:
                self._fail(err)
            self._check_io()

    def _fail(self, err: BaseException):
        self.abort()
        raise output_error(self.path, err) from err

    def _check_io(self) -> None:
        """Raise OutputError (after aborting) if a write under HDF5 failed."""
        if self._io is not None and self._io.error is not None:
            self._fail(self._io.error)

    def _start(self) -> None:
        """Create the per-frame datasets (shapes from the first frame)."""
        f = self._file
        for k, (shape, dtype) in self._specs.items():
            f.create_dataset(k, shape=(0, *shape), maxshape=(None, *shape), dtype=dtype,
                             chunks=(1, *(max(1, d) for d in shape)))
        f.attrs["frame_keys"] = list(self.frame_keys)

    def add(self, t: float, frame: dict) -> None:
        first = not self._specs
        t, arrays = self._check(t, frame)
        k = self._count
        with shielded(strict=True):
            try:
                if first:
                    self._start()
                for name, a in arrays.items():
                    ds = self._file[name]
                    ds.resize(k + 1, axis=0)
                    ds[k] = a
                self._file["t"].resize(k + 1, axis=0)
                self._file["t"][k] = t
                if (k + 1) % self.flush_every == 0:
                    self._file.flush()
            except OSError as err:
                self._fail(err)
            self._check_io()
            self._count = k + 1  # only now: an add cut short is trimmed away at close()

    def close(self) -> Path:
        done = self._closed_path()
        if done:
            return done
        f = self._file
        with shielded(strict=True):  # a signal now is handled once the file is in place
            try:
                if not self._specs:  # no frame: empty datasets, N from the static arrays
                    self._specs, self.frame_keys = self._default_specs(), FRAME_REQUIRED
                    self._start()
                for name in ("t", *self.frame_keys):
                    f[name].resize(self._count, axis=0)  # drop a frame whose add() an exception cut short
                f.flush()
                f.close()
                self._file = None
                self._io.close()
            except OSError as err:
                self._fail(err)
            self._check_io()
            self._state = "aborted"  # unless the rename succeeds
            self._pending.commit()  # removes the temporary file if it fails
            self._state = "closed"
        return self.path

    def abort(self) -> None:
        if self._state != "open":
            return
        self._state = "aborted"
        with shielded(strict=True):
            if self._io is not None:
                self._io.drop = True  # HDF5 may still write while closing: nothing reaches the disk
            if self._file is not None:
                try:
                    self._file.close()
                except Exception:  # noqa: BLE001 - the file is being thrown away
                    pass
                self._file = None
            if self._io is not None:
                self._io.close()
        self._pending.discard()
