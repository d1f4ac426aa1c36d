"""Non-finite recorded values (NaN or inf): how many frames and particles of a trajectory hold
them, found before it is rendered or exported (`render` warns, or refuses when nothing at all
could be drawn; `export` warns and writes the numbers as they are)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FiniteScan:
    frames: int
    """frames in the trajectory"""
    particles: int
    """particles (slots) per frame"""
    bad_frames: int
    """frames where some living particle has a NaN or inf in x or v"""
    bad_particles: int
    """particles with a NaN or inf in x or v while alive, in any frame"""
    drawable: bool
    """some frame has a living particle at a finite position"""

    def warning(self, where: str, consequence: str) -> str | None:
        """The one-line warning (None when every value is finite)."""
        if not self.bad_frames:
            return None
        return (f"warning: {where}: {self.bad_frames:,} of {self.frames:,} frames hold NaN or inf positions or "
                f"velocities, for {self.bad_particles:,} of {self.particles:,} particles; {consequence}")


def scan_finite(data) -> FiniteScan:
    """Read x, v and alive of every frame of a TrajectoryData (one frame at a time: flat memory)."""
    bad = np.zeros(data.n, dtype=bool)
    bad_frames, drawable = 0, False
    for k in range(len(data)):
        alive = np.asarray(data.frame_value("alive", k), bool)
        finite_x = np.isfinite(data.frame_value("x", k)).all(axis=1)
        finite = finite_x & np.isfinite(data.frame_value("v", k)).all(axis=1)
        here = alive & ~finite
        bad |= here
        bad_frames += bool(here.any())
        drawable = drawable or bool((alive & finite_x).any())
    return FiniteScan(len(data), data.n, bad_frames, int(bad.sum()), drawable)
