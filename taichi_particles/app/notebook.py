"""Simulations, trajectories and videos shown inline in Jupyter.

    tp.show(sim)                  # a still of the current state (PNG, software renderer)
    tp.show(traj)                 # an inline HTML5 video of the recorded frames (mp4, base64)
    tp.show(traj, last_frame=True)
    tp.show("out/ball.mp4")       # what film() / `taichi-particles render` wrote: a video player

Inside a running IPython, importing taichi_particles calls `register()`: a cell ending in `sim`
shows the still, one ending in `traj` the video, one ending in a Figure (`tp.plot`) the plot.
`simulation_png`, `trajectory_mp4` and `trajectory_html` give the bytes and text themselves (no
IPython needed). Videos are small by default: VIDEO_SIZE pixels, at most MAX_FRAMES frames.
"""
from __future__ import annotations

import base64
import tempfile
from pathlib import Path

import numpy as np

VIDEO_SIZE = (512, 288)
"""default (width, height) [pixels] of an inline video (multiples of 16: H.264 keeps them)"""
STILL_SIZE = VIDEO_SIZE
"""default (width, height) [pixels] of a still: the video's, so one renderer (compiled once) draws both"""
MAX_FRAMES = 90
"""most frames of an inline video (3 s at 30 fps); a longer recording plays faster than real time"""
ACCEPTED = ("a Simulation", "a Trajectory (Simulation.run)", "a trajectory file (.npz, .h5)",
            "a video or picture file (.mp4, .gif, .png)", "a folder of PNG frames", "a matplotlib Figure")


_RENDERERS: dict = {}
"""software renderers by (width, height, shading options), kept: a new one compiles its kernels (seconds)"""


def renderer_for(spec):
    """The software renderer for a [render] table's size and shading (made once, then reused)."""
    from ..render.base import shading_options
    from ..render.probe import make_renderer
    from ..runtime import init

    init("cpu")
    options = shading_options(spec)
    key = (spec.width, spec.height, *sorted(options.items()))
    if key not in _RENDERERS:
        _RENDERERS[key] = make_renderer("software", spec.width, spec.height, **options)[0]
    return _RENDERERS[key]


def _png(image: np.ndarray) -> bytes:
    import imageio.v2 as iio

    return iio.imwrite("<bytes>", np.asarray(image, np.uint8), format="PNG")


def _spec(render, width: int, height: int, fps: float | None = None):
    """The [render] table `render` (a RenderSpec) at width × height [pixels] (and `fps` [1/s])."""
    update = {"width": int(width), "height": int(height)}
    if fps is not None:
        update["fps"] = float(fps)
    return render.model_copy(update=update)


def simulation_image(sim, width: int = STILL_SIZE[0], height: int = STILL_SIZE[1]) -> np.ndarray:
    """A picture (height, width, 3) uint8 of the simulation's current state, drawn by the software
    renderer with the scene's [render] look; the camera frames the particles as they are now."""
    from ..render.draw import draw_frame
    from ..render.look import look_from_header

    frame = sim.snapshot()
    spec = _spec(sim.scene.render, width, height)
    alive = np.asarray(frame["alive"], bool)
    look = look_from_header(sim.model.header, spec, np.asarray(frame["x"])[alive], default_camera="fixed")
    return draw_frame(renderer_for(spec), look, frame)


def simulation_png(sim, width: int = STILL_SIZE[0], height: int = STILL_SIZE[1]) -> bytes:
    """simulation_image as PNG bytes."""
    return _png(simulation_image(sim, width, height))


def trajectory_data(traj):
    """A TrajectoryData (io.read_trajectory's type) of an in-memory Trajectory; one unchanged."""
    from ..io import Trajectory
    from ..io.trajectory_read import TrajectoryData

    if not isinstance(traj, Trajectory):
        return traj
    if not len(traj):
        raise ValueError("the trajectory has no frames: nothing to show")
    keys = tuple(traj.frames[0])
    arrays = {k: traj.stacked(k) for k in keys}
    return TrajectoryData(Path("trajectory"), traj.t, keys, arrays, dict(traj.static))


def video_plan(t, fps: float, max_frames: int = MAX_FRAMES) -> tuple[np.ndarray, float]:
    """(how many times each recorded frame is shown (F,), speed): real time (speed 1) when that
    takes at most `max_frames` video frames, else faster, so that it takes about max_frames."""
    from .replay import playback

    t = np.asarray(t, np.float64)
    if len(t) < 2:
        return np.ones(len(t), int), 1.0
    span = float(t[-1] - t[0])
    speed = max(1.0, span * fps / max(max_frames - 1, 1))
    return playback(t, fps, speed), speed


def trajectory_mp4(traj, width: int = VIDEO_SIZE[0], height: int = VIDEO_SIZE[1], fps: float | None = None,
                   max_frames: int = MAX_FRAMES) -> bytes:
    """An H.264 mp4 (bytes) of a Trajectory or trajectory file's frames, drawn by the software
    renderer with its recorded [render] look at width × height [pixels], `fps` (default the
    recorded [render] fps), at real time or faster (video_plan)."""
    from ..render.look import look_for_trajectory

    data = trajectory_data(traj)
    if not len(data):
        raise ValueError("the trajectory has no frames: nothing to show")
    look = look_for_trajectory(data, {"width": int(width), "height": int(height), "fps": fps}, "trajectory")
    times, speed = video_plan(data.t, look.spec.fps, max_frames)
    with tempfile.TemporaryDirectory(prefix="taichi_particles_show_") as folder:
        path = Path(folder) / "video.mp4"
        _write_movie(look, data, times, speed, path)
        return path.read_bytes()


def _write_movie(look, data, times, speed: float, path: Path) -> None:
    """Draw the shown frames (times: repeats per recorded frame) into an mp4 with the kept renderer
    (a following or orbiting camera moved by the Movie)."""
    from ..render.movie import Movie

    movie = Movie(look, [str(path)], "software", "trajectory", renderer=renderer_for(look.spec))
    movie.speed = speed
    try:
        for shown, t, frame in zip(times, data.t, data.frames()):
            if shown:
                movie.add(frame, repeat=int(shown), t=float(t))
    except BaseException:
        movie.abort()
        raise
    movie.close()


def trajectory_last_png(traj, width: int = STILL_SIZE[0], height: int = STILL_SIZE[1]) -> bytes:
    """The last recorded frame as PNG bytes (the camera framing every frame, as the video's)."""
    from ..render.draw import draw_frame
    from ..render.look import look_for_trajectory

    data = trajectory_data(traj)
    if not len(data):
        raise ValueError("the trajectory has no frames: nothing to show")
    look = look_for_trajectory(data, {"width": int(width), "height": int(height)}, "trajectory")
    return _png(draw_frame(renderer_for(look.spec), look, data.frame(-1)))


def video_html(mp4: bytes, width: int | None = None) -> str:
    """An HTML5 <video> that plays the mp4 bytes inline (base64 data URL), looping."""
    size = f' width="{int(width)}"' if width else ""
    data = base64.b64encode(mp4).decode("ascii")
    return (f'<video controls loop autoplay muted playsinline{size}>'
            f'<source src="data:video/mp4;base64,{data}" type="video/mp4"></video>')


def trajectory_html(traj, width: int = VIDEO_SIZE[0], height: int = VIDEO_SIZE[1], fps: float | None = None,
                    max_frames: int = MAX_FRAMES) -> str:
    """trajectory_mp4 as an inline HTML5 video."""
    return video_html(trajectory_mp4(traj, width, height, fps, max_frames), width)


def trajectory_text(traj) -> str:
    """One line about a Trajectory: frames, particles, times [s]."""
    if not len(traj):
        return "Trajectory: no frames"
    n = len(np.asarray(traj.frames[0]["x"]))
    return (f"Trajectory: {len(traj)} frames of {n} particle{'s' if n != 1 else ''}, t = {traj.t[0]:g} to "
            f"{traj.t[-1]:g} s (x, v: (F, N, 3) arrays)")


def figure_png(fig) -> bytes:
    """A matplotlib Figure as PNG bytes (120 dpi)."""
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    return buffer.getvalue()


def _display():
    try:
        from IPython import display
    except ImportError:
        raise ModuleNotFoundError("show() displays in Jupyter and needs IPython (pip install ipykernel); "
                                  "without it use simulation_png / trajectory_mp4 or film()") from None
    return display


def _show_path(path: Path, display, last_frame: bool, size: dict):
    suffix = path.suffix.lower()
    if path.is_dir():
        pngs = sorted(path.glob("*.png"))
        if not pngs:
            raise ValueError(f"show: {path} is a folder without PNG frames")
        return display.Image(filename=str(pngs[-1]))
    if not path.is_file():
        raise FileNotFoundError(f"show: {path}: no such file")
    if suffix == ".mp4":
        return display.HTML(video_html(path.read_bytes()))
    if suffix in (".gif", ".png"):
        return display.Image(filename=str(path))
    if suffix in (".npz", ".h5", ".hdf5"):
        from ..io import read_trajectory

        with read_trajectory(path) as data:
            return _show_trajectory(data, display, last_frame, size)
    raise TypeError(f"show: cannot show {path} (accepted: {', '.join(ACCEPTED)})")


def _show_trajectory(data, display, last_frame: bool, size: dict):
    if last_frame:
        return display.Image(data=trajectory_last_png(data, *size.get("still", STILL_SIZE)), format="png")
    return display.HTML(trajectory_html(data, *size.get("video", VIDEO_SIZE), fps=size.get("fps"),
                                        max_frames=size.get("max_frames", MAX_FRAMES)))


def show(obj, *, width: int | None = None, height: int | None = None, fps: float | None = None,
         max_frames: int = MAX_FRAMES, last_frame: bool = False):
    """An IPython display object for `obj` (a cell ending in it shows it; or `display(show(obj))`):
    a Simulation: a still of its current state (PNG); a Trajectory or trajectory file: an inline
    video (or its last frame, `last_frame=True`); an .mp4: a video player; a .gif / .png or a
    folder of PNG frames: the picture (the last frame); a matplotlib Figure: itself.
    width, height [pixels]: default STILL_SIZE for pictures, VIDEO_SIZE for videos."""
    from matplotlib.figure import Figure

    from ..engine.simulation import Simulation
    from ..io import Trajectory
    from ..io.trajectory_read import TrajectoryData

    display = _display()
    size = {}
    if width is not None or height is not None:
        size["still"] = size["video"] = (width or STILL_SIZE[0], height or STILL_SIZE[1])
    size.update(fps=fps, max_frames=max_frames)
    if isinstance(obj, Figure):
        return obj
    if isinstance(obj, Simulation):
        return display.Image(data=simulation_png(obj, *size.get("still", STILL_SIZE)), format="png")
    if isinstance(obj, (Trajectory, TrajectoryData)):
        return _show_trajectory(obj, display, last_frame, size)
    if isinstance(obj, (str, Path)):
        return _show_path(Path(obj), display, last_frame, size)
    raise TypeError(f"show: cannot show a {type(obj).__name__} (accepted: {', '.join(ACCEPTED)})")


def register(shell=None) -> bool:
    """Teach IPython's display formatters our types: Simulation → image/png (a still; a closed one:
    its text only), Trajectory →
    text/html (a video) and a one-line text/plain, matplotlib Figure → image/png where no formatter shows it yet. `shell`:
    default the running IPython; returns False when there is none."""
    if shell is None:
        try:
            from IPython import get_ipython
        except ImportError:
            return False
        shell = get_ipython()
    if shell is None:
        return False
    from matplotlib.figure import Figure

    from ..engine.simulation import Simulation
    from ..io import Trajectory

    formatters = shell.display_formatter.formatters
    formatters["image/png"].for_type(Simulation, lambda sim: None if sim.closed else simulation_png(sim))
    formatters["text/html"].for_type(Trajectory, trajectory_html)
    formatters["text/plain"].for_type(Trajectory, lambda traj, printer, cycle: printer.text(trajectory_text(traj)))
    png = formatters["image/png"]
    if Figure not in png.type_printers:  # matplotlib's inline backend registers its own when active
        png.for_type(Figure, figure_png)
    return True
