"""Write rendered frames to a PNG directory, an MP4 (H.264) or a GIF.

Nothing half-written is left at the target: an MP4 or GIF is written to a hidden
temporary name beside it and renamed into place by a successful close(); each
PNG is written to a temporary name and renamed. A failed write (disk full,
folder gone, ffmpeg stopped) raises OutputError and removes the temporary file.
"""
from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from ..io.interrupt import shielded
from ..io.paths import OutputError, PendingOutput, atomic_output, output_error

FORMATS = {".mp4": "H.264 video (imageio-ffmpeg)", ".gif": "animated GIF (imageio)",
           "directory": "PNG frames frame_00000.png, ... (a path without extension, or an existing directory)"}


def _kind(path: Path) -> str:
    if path.is_dir() or path.suffix == "":
        return "dir"
    ext = path.suffix.lower()
    if ext in (".mp4", ".gif"):
        return ext[1:]
    choices = "; ".join(f"{k}: {v}" for k, v in FORMATS.items())
    raise ValueError(f"cannot write frames to {str(path)!r}: unknown extension {path.suffix!r} (choose {choices})")


def mp4_problem(path) -> str | None:
    """Why the MP4 at `path` is unfinished (a box cut short, no `moov` index), or None.
    Walks the top-level boxes only: cheap, and what a player needs first."""
    size, pos, kinds = os.path.getsize(path), 0, set()
    with open(path, "rb") as fh:
        while pos < size:
            fh.seek(pos)
            head = fh.read(16)
            if len(head) < 8:
                return "the file ends inside a box header"
            length, kind = struct.unpack(">I4s", head[:8])
            if length == 1 and len(head) == 16:
                length = struct.unpack(">Q", head[8:])[0]
            elif length == 0:
                length = size - pos
            if length < 8 or pos + length > size:
                return f"the {kind.decode('latin-1')!r} box is cut short"
            kinds.add(kind)
            pos += length
    return None if b"moov" in kinds else "no moov index box"


def _forget(writer) -> None:
    """Make an imageio writer whose close() failed forget its work, so that its
    ``__del__`` does not try again (and print a second traceback) after the error
    was reported: the v2 wrapper's `closed` flag and the Pillow plugin's frame list."""
    pending = getattr(getattr(writer, "instance", None), "images_to_write", None)
    if isinstance(pending, list):
        pending.clear()
    try:
        writer.closed = True
    except Exception:  # noqa: BLE001 - not an imageio v2 wrapper
        pass


class FrameWriter:
    """Sink for (H, W, 3) uint8 RGB frames (row 0 = top), chosen by the output path.

    - a directory (existing, or a path without extension, created): PNG files
      ``frame_00000.png``, ``frame_00001.png``, ...;
    - ``*.mp4``: H.264, yuv420p, ``quality`` 0–10 (imageio-ffmpeg); odd widths
      or heights are padded by repeating the last column / row, because yuv420p
      needs even sizes;
    - ``*.gif``: animated GIF, looping forever (Pillow merges identical
      consecutive frames into one longer frame, so a reader may count fewer
      frames than ``frame_count``; the playing time is unchanged).

    All frames must have the size of the first.  Use as a context manager or call
    :meth:`close`; :meth:`abort` throws the video away.  Write failures raise
    :class:`~taichi_particles.io.OutputError`; an earlier file at the target is
    only replaced by a finished one.

    Args:
        path: output file or directory.
        fps: frames per second (MP4, GIF).
        quality: MP4 quality, 0 (worst) to 10 (best).
    """

    def __init__(self, path, fps: float = 30.0, quality: float = 8.0):
        self.path = Path(path)
        self.kind = _kind(self.path)
        self.fps = float(fps)
        if self.fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}")
        self.quality = quality
        self.frame_count = 0
        self._shape = None
        self._writer = None
        self._file = None  # the GIF's open file: ours, so its write errors reach us
        self._closed = False
        self._pending = None if self.kind == "dir" else PendingOutput(self.path)
        if self.kind == "dir":
            self.path.mkdir(parents=True, exist_ok=True)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)

    def __len__(self) -> int:
        return self.frame_count

    def write(self, frame) -> None:
        """Append one frame, (H, W, 3) uint8 (float frames in [0, 1] are converted)."""
        if self._closed:
            raise RuntimeError(f"FrameWriter for {self.path} is closed")
        f = np.asarray(frame)
        if f.ndim != 3 or f.shape[2] != 3:
            raise ValueError(f"frame must have shape (H, W, 3), got {f.shape}")
        if f.dtype != np.uint8:
            f = (np.clip(f, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        if self._shape is None:
            self._shape = f.shape
        elif f.shape != self._shape:
            raise ValueError(f"frame {self.frame_count} has shape {f.shape}, earlier frames {self._shape}")
        import imageio.v2 as iio

        if self.kind == "dir":
            data = iio.imwrite("<bytes>", f, format="PNG")  # encoded in memory; the disk I/O is ours
            with atomic_output(self.path / f"frame_{self.frame_count:05d}.png", fsync=False) as tmp:
                tmp.write_bytes(data)
            self.frame_count += 1
            return
        if self.kind == "mp4":
            h, w = f.shape[:2]
            if h % 2 or w % 2:
                f = np.pad(f, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
        try:
            with shielded():  # a signal mid-frame would make imageio-ffmpeg kill ffmpeg
                if self._writer is None:
                    self._writer = self._open(iio)
                self._writer.append_data(f)
                self.frame_count += 1
        except (OSError, RuntimeError) as err:
            self.abort()
            raise output_error(self.path, err) from err

    def _open(self, iio):
        tmp = self._pending.tmp
        if self.kind == "mp4":
            return iio.get_writer(tmp, format="FFMPEG", mode="I", fps=self.fps, codec="libx264",
                                  pixelformat="yuv420p", quality=self.quality, macro_block_size=1)
        self._file = open(tmp, "wb")
        return iio.get_writer(self._file, format="GIF", mode="I", duration=1000.0 / self.fps, loop=0)

    def _drop_file(self) -> None:
        file, self._file = self._file, None
        if file is not None:
            try:
                file.close()
            except OSError:
                pass

    def close(self) -> None:
        """Finish the file with the frames so far and rename it into place (idempotent).
        Raises OutputError (and removes the temporary file) if it cannot be finished."""
        if self._closed:
            return
        self._closed = True
        writer, self._writer = self._writer, None
        if writer is None:
            return  # no frames: nothing is written
        with shielded():  # a signal now is raised once the file is in place
            try:
                writer.close()
                if self._file is not None:
                    file, self._file = self._file, None
                    file.close()
                problem = mp4_problem(self._pending.tmp) if self.kind == "mp4" else None
                if problem:
                    why = f"ffmpeg did not finish the video: {problem}, see ffmpeg's message above"
                    raise output_error(self.path, why)
            except (OSError, RuntimeError) as err:
                _forget(writer)
                self._drop_file()
                self._pending.discard()
                raise output_error(self.path, err) from err
            except BaseException:
                _forget(writer)
                self._drop_file()
                self._pending.discard()
                raise
            self._pending.commit()

    def abort(self) -> None:
        """Stop writing and remove the unfinished MP4 / GIF; PNGs already written stay (idempotent)."""
        self._closed = True
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.close()
            except Exception:  # noqa: BLE001 - the file is thrown away
                _forget(writer)
        self._drop_file()
        if self._pending is not None:
            self._pending.discard()

    def __enter__(self):
        return self

    def __exit__(self, kind, err, tb):
        """Close (an interrupted run keeps its frames so far), except after an OutputError: abort."""
        if isinstance(err, OutputError):
            self.abort()
        else:
            self.close()
