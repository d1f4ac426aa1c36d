"""`taichi-particles render TRAJ`: a recorded trajectory played back into a video or PNG frames,
without simulating again."""
import math
import sys
import time

import numpy as np

from ..errors import OUTPUT_FAULT, OptionError, TrajectoryError
from .run import camera_option, check_outputs, close_outputs, open_movie, report


MAX_VIDEO_FRAMES = 1_000_000
"""the most video frames `render` makes (9 h of video at 30 fps): a slower --speed is refused"""


def video_frames(t: np.ndarray, fps: float, speed: float) -> float:
    """How many video frames playback makes: ⌊(t[-1] − t[0])·fps / speed⌋ + 1, as a float (it may
    be astronomically many, or inf, for a tiny speed: nothing is built to count them)."""
    span = (float(t[-1]) - float(t[0])) * fps / speed if len(t) > 1 else 0.0
    return math.floor(span + 1e-9) + 1.0 if math.isfinite(span) else math.inf


def check_speed(t: np.ndarray, fps: float, speed: float, where: str) -> None:
    """Refuse (OptionError on --speed, exit status 2) a playback of more than MAX_VIDEO_FRAMES."""
    shown = video_frames(t, fps, speed)
    if shown > MAX_VIDEO_FRAMES:
        span = float(t[-1]) - float(t[0])
        slowest = span * fps / (MAX_VIDEO_FRAMES - 1)
        count = f"{shown:,.0f}" if shown < 1e15 else f"about {shown:.3g}" if math.isfinite(shown) else "more than 1e308"
        raise OptionError(("--speed",), f"{speed:g} would make {count} video frames of the {span:g} s recorded, at "
                                        f"{fps:g} fps (at most {MAX_VIDEO_FRAMES:,}): give --speed {slowest:.3g} or "
                                        "more, or a lower --fps", file=where)


def playback(t: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """How many times each recorded frame is shown, (F,) int: video frame j shows the sim time
    t[0] + j·speed / fps [s], j = 0 … ⌊(t[-1] − t[0])·fps / speed⌋, with the recorded frame
    nearest to it (frames between two shown ones are skipped, a sparse recording repeats).
    Builds the video's frame times: check_speed first."""
    t = np.asarray(t, np.float64)
    shown = int(video_frames(t, fps, speed))
    want = t[0] + np.arange(shown) * (speed / fps)
    right = np.clip(np.searchsorted(t, want), 1, len(t) - 1)  # t[right - 1] <= want <= t[right]
    nearest = np.where(t[right] - want < want - t[right - 1], right, right - 1)
    return np.bincount(nearest, minlength=len(t))


def render_trajectory(path, out=None, frames=None, renderer=None, quiet=False, speed=1.0, camera=None,
                      **overrides) -> int:
    """Render a trajectory file (.npz or .h5) without simulating again; frames are read one
    at a time, so a long .h5 renders in flat memory. It plays at `speed` (simulated seconds
    per second of video, 1: real time) from the time stamps (see playback); `camera`: the
    --camera text (default: every frame's bounds)."""
    from .. import runtime
    from ..io import Interrupted, OutputError, interruptible, read_trajectory
    from ..io.finite import scan_finite
    from ..render.look import look_for_trajectory

    where = str(path)
    outs = [p for p in (out, frames) if p]
    if not outs:
        raise OptionError((), "nothing to write: give --out VIDEO and/or --frames DIR", file=where)
    check_outputs(where, {"video": (out, ("--out",)), "frames": (frames, ("--frames",))})
    with read_trajectory(path) as data:
        if not len(data):
            raise TrajectoryError((), "the trajectory has no frames: nothing to render", file=where)
        finite = scan_finite(data)
        if finite.bad_particles and not finite.drawable:  # a video of empty frames would say nothing
            raise TrajectoryError(("x",), f"nothing to draw: every living particle of all {finite.frames:,} frames "
                                          f"has a NaN or inf position ({finite.bad_particles:,} of "
                                          f"{finite.particles:,} particles; did the run blow up before its first "
                                          "frame?)", file=where)
        warning = finite.warning(where, "those particles are not drawn in those frames")
        if warning:
            print(warning, file=sys.stderr)
        cam = camera_option(camera)
        look = look_for_trajectory(data, {**overrides, "camera": cam}, where)
        check_speed(data.t, look.spec.fps, speed, where)  # before a movie is opened or anything is built
        runtime.init("cpu")
        movie = open_movie(look, outs, renderer or look.spec.renderer, quiet, where)
        movie.speed = speed
        times = playback(data.t, look.spec.fps, speed) if len(data) > 1 else np.ones(1, int)
        t0, status = time.perf_counter(), 0
        try:
            with interruptible():
                for shown, t, frame in zip(times, data.t, data.frames()):
                    if shown:
                        movie.add(frame, repeat=int(shown), t=float(t))
        except Interrupted as err:
            status = err.status
            print(f"{where}: interrupted by {err.signal_name} after {movie.frames} frames", file=sys.stderr)
        except OutputError as err:
            print(f"error: {err}", file=sys.stderr)
            movie.abort()
            return OUTPUT_FAULT
    wrote, errors = close_outputs(None, movie, None, outs)
    return report(wrote, errors, quiet, status, f" in {time.perf_counter() - t0:.2f} s")
