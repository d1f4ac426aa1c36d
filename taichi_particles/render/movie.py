"""Videos: a running simulation or a recorded trajectory drawn frame by frame (draw.py) into
frame writers (a video file, a folder of PNGs), with a camera that follows or stays.

`run --out video.mp4` renders while it simulates; `render traj.npz` renders a dump without
simulating again.
"""
import sys
import time

import numpy as np

from ..io import OutputError
from ..scene.schema import CameraSpec, RenderSpec
from . import overlays
from .base import shading_options
from .camera import Camera, FollowCamera, in_view
from .draw import draw_frame
from .frame_writer import FrameWriter
from .look import Look, framing_points
from .probe import make_renderer


def steps_per_frame(spec: RenderSpec, dt: float) -> int:
    return spec.frame_steps(dt)


def video_words(frames: int, fps: float, speed: float) -> str:
    """'3.0 s of video, real time (speed 1)': the video's length [s] = frames / fps and its
    speed = simulated seconds per second of video."""
    if abs(speed - 1.0) < 1e-6:
        how = "real time"
    else:
        how = "slow motion" if speed < 1 else "fast motion"
    return f"{frames / fps:.1f} s of video, {how} (speed {speed:.3g})"


class Movie:
    """One renderer and frame writers (video file, PNG folder); `add(frame)`
    draws a frame once and writes it to each. Output paths are checked here,
    before any simulating, so a bad path loses no work."""

    def __init__(self, look: Look, outs: list[str], renderer_kind: str, where: str = "", renderer=None):
        """renderer: one made already for this look's size and shading, of kind `renderer_kind`, to
        draw with and leave open (a notebook keeps one); default: a new one, closed with the Movie."""
        self.look, self.where = look, where
        self.speed = 1.0
        """simulated seconds per second of video (for the report)"""
        spec = look.spec
        extras = overlays.Overlays(spec, len(look.radius), look.mass)  # bad [render] vectors fail before any file is opened
        self.overlays = extras if extras.active else None
        """trails, colour by a quantity, HUD, arrows ([render]); None when the scene asks for none"""
        self.follow = None if look.camera_mode == "fixed" else FollowCamera(
            spec.width / spec.height, spec.fps, orbit_period=12.0 if look.camera_mode == "orbit" else None)
        self.watch = look.camera_mode == "fixed" and isinstance(spec.camera, CameraSpec)
        """a camera the user fixed: say once when particles leave its view"""
        self.lost_at: int | None = None
        """first frame (from 0) with a living particle outside the fixed camera's view"""
        self.cameras: list[Camera] = []
        """the camera of each frame written"""
        self.writers = [FrameWriter(out, fps=look.spec.fps) for out in outs]
        self.owns_renderer = renderer is None
        if renderer is None:
            renderer, renderer_kind = make_renderer(renderer_kind, look.spec.width, look.spec.height,
                                                    **shading_options(look.spec))
        self.renderer, self.renderer_name = renderer, renderer_kind
        self.render_s = 0.0
        """seconds spent drawing frames"""
        self.write_s = 0.0
        """seconds spent encoding and writing them"""
        self.frames = 0

    def aim(self, frame: dict) -> None:
        """Move a following camera to the frame, or check that a fixed one still sees it."""
        look = self.look
        x = frame["x"][np.asarray(frame["alive"], bool)]
        if self.follow is not None:
            points = look.orbit_points if look.orbit_points is not None else framing_points(x, look.ground, look.framing)
            if len(points):
                look.camera = self.follow.update(points)
        elif self.watch and self.lost_at is None and len(x):
            x = x[np.isfinite(x).all(axis=1)]
            lo, hi = x.min(axis=0), x.max(axis=0)  # the frustum is convex: corners inside -> all inside
            corners = np.array([[a[0], b[1], c[2]] for a in (lo, hi) for b in (lo, hi) for c in (lo, hi)])
            size = (look.spec.width, look.spec.height)
            if not in_view(look.camera, corners, *size).all() and not in_view(look.camera, x, *size).all():
                self.lost_at = self.frames
                print(f"warning: {self.where + ': ' if self.where else ''}particles left the camera's view at "
                      f"frame {self.frames} ([render] camera is fixed; camera = \"follow\" keeps them in frame)",
                      file=sys.stderr)
        self.cameras.append(look.camera)

    def add(self, frame: dict, repeat: int = 1, t: float | None = None) -> None:
        """Draw a recorded frame (see draw_frame) at simulated time `t` [s] (default: frames ×
        speed / fps) and write it `repeat` times to every output."""
        t0 = time.perf_counter()
        self.aim(frame)
        if t is None:
            t = self.frames * self.speed / self.look.spec.fps
        image = draw_frame(self.renderer, self.look, frame, overlays=self.overlays, t=t)
        if self.overlays is not None:
            self.overlays.advance()
        t1 = time.perf_counter()
        for writer in self.writers:
            for _ in range(repeat):
                writer.write(image)
        self.cameras += [self.look.camera] * (repeat - 1)
        self.frames += repeat
        self.render_s += t1 - t0
        self.write_s += time.perf_counter() - t1

    def close(self) -> None:
        """Finish every output; an OutputError from one is raised after the others are closed."""
        failure = None
        for writer in self.writers:
            try:
                writer.close()
            except OutputError as err:
                failure = failure or err
        self.close_renderer()
        if failure is not None:
            raise failure

    def abort(self) -> None:
        """Discard the outputs (nothing half-written is left behind)."""
        for writer in self.writers:
            writer.abort()
        self.close_renderer()

    def close_renderer(self) -> None:
        if self.owns_renderer:
            self.renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


