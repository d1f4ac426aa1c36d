"""Output paths: check them before simulating, write them atomically.

`check_output` runs before any work, so a bad `--dump`, `--out` or `--frames`
costs nothing.  `atomic_output` (and `PendingOutput` under it) writes to a
hidden temporary name beside the target and renames it into place only once
the file is complete: a failed or interrupted write never replaces an earlier
good file, and two runs writing the same target each leave a complete file
(the last one to finish wins).
"""
from __future__ import annotations

import itertools
import os
import re
import tempfile
from contextlib import contextmanager
from pathlib import Path

from ..errors import OutputPathError

SUFFIXES = {"trajectory": (".npz", ".h5", ".hdf5"), "video": (".mp4", ".gif")}
"""the file suffixes each kind of output accepts ("frames" is a folder)"""

_serial = itertools.count(1)


class OutputError(Exception):
    """Writing an output failed (disk full, I/O error, folder gone).

    ``str()`` is one line naming the path, the OS's reason and what became of
    the earlier file, e.g. ``cannot write out/traj.h5: No space left on device
    (nothing replaced the earlier file)``.
    """

    def __init__(self, path, reason: str, note: str = ""):
        self.path = Path(path)
        self.reason = reason
        self.note = note
        super().__init__(str(self))

    def __str__(self) -> str:
        return f"cannot write {self.path}: {self.reason}" + (f" ({self.note})" if self.note else "")


def os_reason(err: BaseException) -> str:
    """A short reason for an OSError, h5py or ffmpeg error: strerror, or the first line."""
    if isinstance(err, OSError) and err.strerror:
        return err.strerror
    text = str(err)
    found = re.search(r"error message = '([^']+)'", text)  # HDF5's wording
    if found:
        return found.group(1)
    first = next((line.strip() for line in text.splitlines() if line.strip()), "")
    return first or type(err).__name__


def output_error(path, err: BaseException | str) -> OutputError:
    """An OutputError for a failed write to `path` (an exception, or the reason in words),
    saying whether an earlier file is still there."""
    note = "nothing replaced the earlier file" if Path(path).exists() else "no file was written"
    return OutputError(path, err if isinstance(err, str) else os_reason(err), note)


def temp_name(path) -> Path:
    """A hidden temporary path beside `path`, unique in this process, with the real
    suffix last: ``out/traj.h5`` → ``out/.traj.partial-1234-1.h5`` (1234: the pid)."""
    path = Path(path)
    return path.with_name(f".{path.stem}.partial-{os.getpid()}-{next(_serial)}{path.suffix}")


class PendingOutput:
    """A file being written at `tmp`, to be renamed to `path` by `commit()` or removed by `discard()`."""

    def __init__(self, path):
        self.path = Path(path)
        """the target"""
        self.tmp = temp_name(self.path)
        """where the data is written until commit()"""

    def commit(self, fsync: bool = True) -> Path:
        """Flush `tmp` to disk (so a delayed write error shows here) and rename it onto `path`.
        Raises OutputError (after removing `tmp`) if that fails."""
        try:
            if fsync:
                fd = os.open(self.tmp, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
            os.replace(self.tmp, self.path)
        except OSError as err:
            self.discard()
            raise output_error(self.path, err) from err
        except BaseException:
            self.discard()
            raise
        return self.path

    def discard(self) -> None:
        """Remove the temporary file, if it is there."""
        try:
            os.unlink(self.tmp)
        except OSError:
            pass  # never created, or its folder is gone: nothing to clean


@contextmanager
def atomic_output(path, fsync: bool = True):
    """Yield a temporary path beside `path`; on normal exit rename it onto `path`.

    On any exception the temporary file is removed and the exception re-raised,
    an OSError as an OutputError; the earlier file at `path` is untouched.
    """
    pending = PendingOutput(path)
    try:
        yield pending.tmp
    except OSError as err:
        pending.discard()
        raise output_error(path, err) from err
    except BaseException:
        pending.discard()
        raise
    pending.commit(fsync)


def check_output(path, kind: str, where: str | None = None, key: tuple = ()) -> Path:
    """Check, before simulating, that an output can be written; return it as a Path.

    Args:
        path: the output: a trajectory or video file, or a folder of PNG frames.
        kind: "trajectory" (.npz, .h5, .hdf5), "video" (.mp4, .gif) or "frames" (a folder).
        where: the scene file (or trajectory) the request came from, for the error.
        key: the key path of the request in that file, e.g. ("output", "trajectory").

    Missing parent folders (for frames: the folder itself) are created, and a
    temporary file is created and removed in the folder: permission bits do not
    tell whether root can write, nor whether the filesystem is read-only.

    Raises:
        OutputPathError: one line naming the path: wrong suffix, a folder where a
        file goes (or a file where the frames folder goes), a parent that is a
        file, or a folder that cannot be created or written.
    """
    p = Path(path)
    what = {"trajectory": "trajectory", "video": "video", "frames": "frames folder"}.get(kind)
    if what is None:
        raise ValueError(f"unknown output kind {kind!r} (trajectory, video or frames)")

    def refuse(message: str):
        raise OutputPathError(key, f"cannot write {what} {p}: {message}", file=where)

    if kind == "frames":
        if p.exists() and not p.is_dir():
            refuse("it is an existing file, not a folder (PNG frames go into a folder)")
        folder = p
    else:
        ok = SUFFIXES[kind]
        if p.suffix.lower() not in ok:
            got = f"suffix {p.suffix!r}" if p.suffix else "no suffix"
            hint = " (PNG frames go to a folder: --frames)" if kind == "video" else ""
            refuse(f"{got} is not one of {', '.join(ok)}{hint}")
        if p.is_dir():
            refuse("it is an existing folder")
        folder = p.parent
    make_writable(folder, refuse, name_folder=True)
    return p


def writable_folder(out, what: str, where: str | None = None) -> Path:
    """Create the output folder `out` (key --out) if needed and prove it writable (a temporary
    file is made and removed); otherwise an OutputPathError, e.g. "--out: cannot write the sweep
    folder /proc/x: No such file or directory". what: "sweep", "export", "benchmark"; where:
    the file the error names first (the scene), if any."""
    folder = Path(out)

    def refuse(message: str):
        raise OutputPathError(("--out",), f"cannot write the {what} folder {folder}: {message}", file=where)

    if folder.exists() and not folder.is_dir():
        refuse("it is an existing file, not a folder")
    make_writable(folder, refuse, name_folder=False)
    return folder


def make_writable(folder: Path, refuse, name_folder: bool) -> None:
    """Create `folder` (and its parents) if needed and prove it writable by making and removing a
    temporary file; otherwise call refuse(message): a parent that is a file, or the OS's reason
    (followed by "(in FOLDER)" when `name_folder`)."""
    for above in [folder, *folder.parents]:
        if above.exists():
            if not above.is_dir():
                refuse(f"{above} is a file, not a folder")
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        refuse(f"{os_reason(err)} (in {folder})" if name_folder else os_reason(err))
