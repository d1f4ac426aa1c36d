"""Frames and videos: a running simulation or a recorded trajectory, through a renderer.

`run --out video.mp4` renders while it simulates; `render traj.npz` renders a
dump without simulating again. Both draw a frame with `draw_frame`.
"""
import json
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from . import overlays
from .io import OutputError
from .render import Camera, FrameWriter, auto_frame, make_renderer
from .render.base import shading_options
from .render.camera import FollowCamera, in_view
from .errors import SceneError
from .scene.schema import CameraSpec, RenderSpec, validated
from .scenery import colliders_from_json, framed, surfaces
from .types import NonNegative, check_number

SPRING_COLOR = (0.75, 0.78, 0.85)
COLLIDER_COLOR = (0.52, 0.58, 0.66)
"""RGB of the colliders' surfaces (spheres, boxes, tilted planes): a neutral blue-grey"""


Count = Annotated[int, BeforeValidator(check_number), Field(ge=0)]


class EmitterLook(BaseModel):
    """How one emitter's particles are drawn: an entry of a trajectory's static
    ``emitters`` (a JSON list, one per emitter in file order)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    offset: Count
    """first global slot of the emitter's pool"""
    capacity: Count
    """slots offset … offset + capacity − 1"""
    blend: Literal["opaque", "alpha", "additive"]
    """"opaque": lit balls like every other particle; "alpha" / "additive": soft discs
    (or streaks) with per-particle alpha = the frame's opacity"""
    streak: NonNegative = 0.0
    """[s]: > 0 draws each particle as a streak from x − v·streak to x (sparks), else a disc / ball"""


def emitters_of(static: dict, n: int, where: str = "") -> list[EmitterLook]:
    """The emitter table of a trajectory's static data, for `n` particles (slots); files
    without emitters (older ones too) give []. A bad table is a SceneError naming the key."""
    if "emitters" not in static:
        return []
    try:
        entries = json.loads(str(static["emitters"]))
    except ValueError:
        raise SceneError(("emitters",), "is not JSON", file=where) from None
    if not isinstance(entries, list):
        raise SceneError(("emitters",), "is not a JSON list of emitter tables", file=where)
    looks, end = [], 0
    for k, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise SceneError(("emitters", k), f"is not a table (got {type(entry).__name__})", file=where)
        try:
            e = validated(EmitterLook, entry)
        except SceneError as err:
            err.file, err.path = where, ("emitters", k) + err.path
            raise
        if e.offset < end:
            raise SceneError(("emitters", k, "offset"), f"{e.offset} overlaps the slots before it (they end at "
                                                         f"{end - 1}; emitters come in file order)", file=where)
        end = e.offset + e.capacity
        if end > n:
            raise SceneError(("emitters", k, "capacity"), f"slots {e.offset}..{end - 1} lie beyond the {n} "
                                                           "particles recorded", file=where)
        looks.append(e)
    return looks


@dataclass
class Look:
    """Everything about a frame that is not the particles' positions."""

    spec: RenderSpec
    camera: Camera
    color: np.ndarray
    radius: np.ndarray
    springs: np.ndarray
    ground: list = field(default_factory=list)
    colliders: list = field(default_factory=list)
    """collider surfaces to draw (scenery.surfaces): (vertices (V, 3) [m], triangles (T, 3)) each"""
    triangles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))
    """mesh surfaces (cloth, soft bodies), (T, 3) particle indices, front counter-clockwise"""
    back_color: np.ndarray | None = None
    """RGB of the triangles' back sides, (T, 3) or (3,); None: the front's (the particles') colours"""
    members: np.ndarray | None = None
    """particles of cloths and soft bodies, bool (N,) (interior ones too); None: the triangles' vertices"""
    camera_mode: str = "fixed"
    """"fixed": `camera` throughout; "follow" / "orbit": Movie moves it every frame (FollowCamera)"""
    framing: list = field(default_factory=list)
    """typed colliders that a following camera frames with the particles (scenery.framed)"""
    orbit_points: np.ndarray | None = None
    """points [m] (P, 3) a moving camera frames in every frame (render TRAJ: every frame's bounds); None: the frame's"""
    emitters: list = field(default_factory=list)
    """EmitterLook per emitter (emitters_of): their slots are drawn by draw_emitters, not as plain balls"""
    mass: np.ndarray | None = None
    """masses [kg] (N,) where known: force arrows ([render] vectors) need them"""
    shown: np.ndarray | None = field(init=False, default=None)
    """particles drawn as balls, bool (N,); None: all ([render] mesh_particles draws mesh vertices too)"""
    shown_springs: np.ndarray = field(init=False)
    """springs drawn as lines, (S', 2): without those between two mesh particles unless [render] mesh_springs"""

    def __post_init__(self):
        if self.members is not None:
            on_mesh = np.asarray(self.members, bool)
        else:
            on_mesh = np.zeros(len(self.radius), bool)
            on_mesh[self.triangles.ravel()] = True
        if on_mesh.any() and not self.spec.mesh_particles:
            self.shown = ~on_mesh
        if self.emitters:
            plain = np.ones(len(self.radius), bool) if self.shown is None else self.shown.copy()
            for e in self.emitters:
                plain[e.offset:e.offset + e.capacity] = False
            self.shown = plain
        s = self.springs
        between_mesh = on_mesh[s[:, 0]] & on_mesh[s[:, 1]] if len(s) else np.zeros(0, bool)
        self.shown_springs = s[~between_mesh] if between_mesh.any() and not self.spec.mesh_springs else s


def framing_points(positions: np.ndarray, ground: list, colliders: list = ()) -> np.ndarray:
    """What an automatic camera frames, (P, 3) [m]: the finite positions, the colliders near
    them (scenery.framed) and the floor under them."""
    points = framed(positions[np.isfinite(positions).all(axis=1)], colliders)
    if len(points) and ground:
        floor = points.copy()
        floor[:, 1] = max(ground)
        points = np.concatenate([points, floor])
    return points


def camera_mode(spec: RenderSpec, default: str = "follow") -> str:
    """"fixed" for a [render] camera table, else "follow" or "orbit" (None: `default`)."""
    if isinstance(spec.camera, CameraSpec):
        return "fixed"
    return spec.camera or default


def camera_for(spec: RenderSpec, positions: np.ndarray, ground: list, colliders: list = ()) -> Camera:
    """The [render] camera table, or one framing the particles (and the floor under them, and the
    colliders near them: framing_points): a moving camera's first picture."""
    if isinstance(spec.camera, CameraSpec):
        c = spec.camera
        return Camera(position=c.position, lookat=c.lookat, up=c.up, fov=c.fov)
    points = framing_points(positions, ground, colliders)
    try:
        camera = auto_frame(points, aspect=spec.width / spec.height)
        camera.basis()  # raises when the view direction does not survive float64 rounding
        return camera
    except ValueError:  # so far from the origin that a float64 camera cannot resolve the view
        scale = float(np.abs(points).max()) if len(points) else 0.0
        raise SceneError(("render", "camera"), f"cannot frame particles {scale:.3g} m from the origin "
                                               "automatically: give [render] camera") from None


def draw_frame(renderer, look: Look, frame: dict, present: bool = False, overlays=None, t: float | None = None):
    """One picture, (H, W, 3) uint8, of a recorded frame ({"x": (N, 3), "alive": (N,), and
    "color", "radius", "opacity" when they change during the run, else the look's); with
    `present`, shown in the renderer's window instead (returns None). Emitters' particles
    are drawn last (draw_emitters). `overlays` (overlays.Overlays, kept by a Movie) adds
    colour by a quantity, trails, arrows and, into the picture, the legend and the HUD
    (simulated time `t` [s])."""
    x, alive = frame["x"], np.asarray(frame["alive"], bool)
    color, radius = frame.get("color", look.color), frame.get("radius", look.radius)
    if overlays is not None:
        color = overlays.colors(frame, color, alive)
    renderer.begin_frame(look.camera, background=look.spec.background)
    if look.spec.ground:
        for height in look.ground:
            renderer.ground(height=height, tile=ground_tile(look.camera))
    draw_colliders(renderer, look)
    springs = look.shown_springs
    if look.spec.springs and len(springs):
        pairs = springs[alive[springs[:, 0]] & alive[springs[:, 1]]]
        renderer.lines(x[pairs[:, 0]], x[pairs[:, 1]], color=SPRING_COLOR)
    draw_mesh(renderer, look, x, alive, color)
    shown = alive if look.shown is None else alive & look.shown
    if shown.all():
        renderer.particles(x, color, radius, velocities=frame.get("v"))
    elif shown.any():
        renderer.particles(x[shown], color[shown], radius[shown],
                           velocities=None if frame.get("v") is None else frame["v"][shown])
    draw_emitters(renderer, look, frame, alive, color, radius)
    if overlays is None:
        return renderer.present() if present else renderer.end_frame()
    overlays.draw_scene(renderer, frame, alive, color, look.spec.background, t)
    if present:
        return renderer.present()
    return overlays.draw_image(renderer.end_frame(), look.camera, t)


def draw_emitters(renderer, look: Look, frame: dict, alive: np.ndarray, color: np.ndarray,
                  radius: np.ndarray) -> None:
    """Each emitter's living slots with its blend mode and per-particle alpha = the frame's
    "opacity" (N,) (1 without): discs (balls when opaque), or, when streak > 0 [s], streaks
    from x − v·streak to x [m]. Dead slots are not drawn."""
    x, opacity = frame["x"], frame.get("opacity")
    for e in look.emitters:
        live = alive[e.offset:e.offset + e.capacity]
        if live.all():  # views, no copies
            pick = slice(e.offset, e.offset + e.capacity)
        elif live.any():
            pick = np.flatnonzero(live) + e.offset
        else:
            continue
        alpha = None if opacity is None else np.asarray(opacity)[pick]
        col, rad, head = np.asarray(color)[pick], np.asarray(radius)[pick], x[pick]
        if e.streak > 0:
            renderer.streaks(head - frame["v"][pick] * e.streak, head, col, rad, blend=e.blend, alpha=alpha)
        else:
            renderer.particles(head, col, rad, blend=e.blend, alpha=alpha)


def draw_mesh(renderer, look: Look, x: np.ndarray, alive: np.ndarray, color: np.ndarray) -> None:
    """The look's surfaces over particle positions x [m] (N, 3), front coloured per vertex by
    `color` (N, 3); triangles touching a dead slot are left out."""
    tris, back = look.triangles, look.back_color
    if len(tris) and not alive.all():
        keep = alive[tris].all(axis=1)
        tris = tris[keep]
        back = back[keep] if back is not None and back.ndim == 2 else back
    if len(tris):
        renderer.mesh(x, tris, color, back_color=back)


def mesh_of(static: dict, where: str = "") -> tuple[np.ndarray, np.ndarray | None]:
    """Triangles (T, 3) int64 and back colours ((T, 3) or (3,) float32, or None) from a
    trajectory's static data; files without meshes give (0, 3) and None."""
    tris = np.asarray(static.get("triangles", np.zeros((0, 3), np.int64))).astype(np.int64).reshape(-1, 3)
    back = static.get("back_color")
    if back is None:
        return tris, None
    back = np.asarray(back)
    if back.dtype.kind not in "fiu" or back.shape not in ((3,), (len(tris), 3)) or not np.isfinite(back).all():
        raise SceneError((), f"not a readable trajectory (back_color has shape {back.shape} ({back.dtype}), "
                             f"expected ({len(tris)}, 3) or (3,) finite colours)", file=where)
    return tris, back.astype(np.float32)


def draw_colliders(renderer, look: Look) -> None:
    """The colliders' surfaces (spheres, boxes, tilted planes), lit, in COLLIDER_COLOR, each
    seen from its free side only (triangles facing away from the camera are left out), so a
    wall or a container's near side never hides the particles."""
    eye = np.asarray(look.camera.position, np.float64)
    for vertices, triangles in look.colliders:
        a, b, c = (vertices[triangles[:, k]] for k in range(3))
        facing = np.einsum("ij,ij->i", np.cross(b - a, c - a), eye - a) > 0
        if facing.any():
            renderer.mesh(vertices, triangles[facing], color=COLLIDER_COLOR)


def ground_tile(camera: Camera) -> float:
    """A checker size that reads well at the camera's distance [m]."""
    distance = float(np.linalg.norm(np.subtract(camera.position, camera.lookat)))
    return 10 ** math.floor(math.log10(max(distance, 1e-3) / 3))


def steps_per_frame(spec: RenderSpec, dt: float) -> int:
    return spec.steps_per_frame or max(1, round(1.0 / (spec.fps * dt)))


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

    def __init__(self, look: Look, outs: list[str], renderer_kind: str, where: str = ""):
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
        self.renderer, self.renderer_name = make_renderer(renderer_kind, look.spec.width, look.spec.height,
                                                            **shading_options(look.spec))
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
        self.renderer.close()
        if failure is not None:
            raise failure

    def abort(self) -> None:
        """Discard the outputs (nothing half-written is left behind)."""
        for writer in self.writers:
            writer.abort()
        self.renderer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def look_for_simulation(sim) -> Look:
    """From a Simulation: what a trajectory of it stores for rendering (trajectory.start_static)."""
    from .trajectory import start_static

    static = start_static(sim)
    ground = [float(h) for h in static["ground"]]
    spec = sim.scene.render
    triangles, back_color = mesh_of(static)
    colliders = sim.scene.typed_params("colliders")
    x = sim.arrays["x"]
    color, radius = sim.arrays["color"].astype(np.float32), sim.arrays["radius"].astype(np.float32)
    return Look(spec, camera_for(spec, x, ground, colliders), color, radius,
                static["springs"], ground, triangles=triangles, back_color=back_color,
                colliders=surfaces(colliders, x), members=static.get("mesh_members"),
                camera_mode=camera_mode(spec), framing=list(colliders),
                emitters=emitters_of(static, len(radius)), mass=sim.arrays.get("mass"))


def look_for_trajectory(data, overrides: dict, where: str = "") -> Look:
    """From a TrajectoryData (io.read_trajectory): the stored [render] table with `overrides`
    (width, fps, ...) applied; the camera frames every frame's particles."""
    try:
        stored = json.loads(str(data.static["render"])) if "render" in data.static else {}
        spec = validated(RenderSpec, {**stored, **{k: v for k, v in overrides.items() if v is not None}})
    except SceneError as err:
        err.file, err.path = where, ("render",) + err.path
        raise
    triangles, back_color = mesh_of(data.static, where)
    corners = []  # each frame's bounding box: the camera sees all of them, memory stays flat
    for frame in data.frames():
        x = frame["x"][np.asarray(frame["alive"], bool)]
        x = x[np.isfinite(x).all(axis=1)]
        if len(x):
            corners += [x.min(axis=0), x.max(axis=0)]
    ground = [float(h) for h in data.static.get("ground", [])]
    first = data.frame(0) if len(data) else {}
    color = first.get("color", data.static.get("color"))
    radius = first.get("radius", data.static.get("radius"))
    points = np.array(corners) if corners else np.zeros((0, 3))
    colliders = colliders_from_json(data.static["colliders"], where) if "colliders" in data.static else []
    emitters = emitters_of(data.static, len(radius), where)
    mode = camera_mode(spec, default="fixed")  # no camera given: every frame's bounds, from one place
    return Look(spec, camera_for(spec, points, ground, colliders), color, radius,
                data.static.get("springs", np.zeros((0, 2), int)), ground, triangles=triangles, back_color=back_color,
                colliders=surfaces(colliders, points), members=data.static.get("mesh_members"), emitters=emitters,
                camera_mode=mode, framing=list(colliders),
                orbit_points=framing_points(points, ground, colliders) if mode == "orbit" else None,
                mass=overlays.masses_of(data.static, len(radius)) if spec.vectors is not None else None)

