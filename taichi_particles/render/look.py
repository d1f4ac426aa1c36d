"""What a frame shows besides the particles' positions (a `Look`): the [render] settings, the
camera, colours and radii, springs, meshes, colliders, emitters, from a Simulation or from a
recorded trajectory."""
import json
from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from ..errors import SceneError, TrajectoryError
from ..scene.schema import CameraSpec, RenderSpec, validated
from ..types import NonNegative, check_number
from . import overlays
from .camera import Camera, auto_frame
from .scenery import colliders_from_json, framed, surfaces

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
    without emitters (older ones too) give []. A bad table is a TrajectoryError naming the key."""
    if "emitters" not in static:
        return []
    try:
        entries = json.loads(str(static["emitters"]))
    except ValueError:
        raise TrajectoryError(("emitters",), "is not JSON", file=where) from None
    if not isinstance(entries, list):
        raise TrajectoryError(("emitters",), "is not a JSON list of emitter tables", file=where)
    looks, end = [], 0
    for k, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise TrajectoryError(("emitters", k), f"is not a table (got {type(entry).__name__})", file=where)
        try:
            e = validated(EmitterLook, entry)
        except SceneError as err:
            raise TrajectoryError(("emitters", k) + err.path, err.message, file=where) from None
        if e.offset < end:
            raise TrajectoryError(("emitters", k, "offset"), f"{e.offset} overlaps the slots before it (they end at "
                                                         f"{end - 1}; emitters come in file order)", file=where)
        end = e.offset + e.capacity
        if end > n:
            raise TrajectoryError(("emitters", k, "capacity"), f"slots {e.offset}..{end - 1} lie beyond the {n} "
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


def mesh_of(static: dict, where: str = "") -> tuple[np.ndarray, np.ndarray | None]:
    """Triangles (T, 3) int64 and back colours ((T, 3) or (3,) float32, or None) from a
    trajectory's static data; files without meshes give (0, 3) and None."""
    tris = np.asarray(static.get("triangles", np.zeros((0, 3), np.int64))).astype(np.int64).reshape(-1, 3)
    back = static.get("back_color")
    if back is None:
        return tris, None
    back = np.asarray(back)
    if back.dtype.kind not in "fiu" or back.shape not in ((3,), (len(tris), 3)) or not np.isfinite(back).all():
        raise TrajectoryError((), f"not a readable trajectory (back_color has shape {back.shape} ({back.dtype}), "
                             f"expected ({len(tris)}, 3) or (3,) finite colours)", file=where)
    return tris, back.astype(np.float32)


def look_for_simulation(sim) -> Look:
    """From a Simulation: what a trajectory of it stores for rendering (trajectory.start_static)."""
    from ..engine.header import start_static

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
        raise TrajectoryError(("render",) + err.path, err.message, file=where) from None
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
