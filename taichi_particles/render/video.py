"""Write rendered frames to a PNG directory, an MP4 (H.264) or a GIF."""
from __future__ import annotations

from pathlib import Path

import numpy as np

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
    :meth:`close`.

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
        self._closed = False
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
            iio.imwrite(self.path / f"frame_{self.frame_count:05d}.png", f)
        elif self.kind == "mp4":
            if self._writer is None:
                self._writer = iio.get_writer(self.path, format="FFMPEG", mode="I", fps=self.fps, codec="libx264",
                                              pixelformat="yuv420p", quality=self.quality, macro_block_size=1)
            h, w = f.shape[:2]
            if h % 2 or w % 2:
                f = np.pad(f, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
            self._writer.append_data(f)
        else:
            if self._writer is None:
                self._writer = iio.get_writer(self.path, format="GIF", mode="I", duration=1000.0 / self.fps, loop=0)
            self._writer.append_data(f)
        self.frame_count += 1

    def close(self) -> None:
        """Finish the file (idempotent)."""
        if not self._closed and self._writer is not None:
            self._writer.close()
        self._writer = None
        self._closed = True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
