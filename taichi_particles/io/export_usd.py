"""A trajectory as one animated USD stage (Pixar's usd-core, the optional extra `usd`).

DIR/trajectory.usd (binary crate), Y up, 1 unit = 1 m, time code k = recorded frame k,
timeCodesPerSecond = 1 / (median spacing of t [s]), so it plays at real time:

    /World             Xform, the default prim
    /World/particles   UsdGeomPoints, time-sampled: points (m, 3) [m], velocities [m/s],
                       widths = 2·radius [m], ids (particle indices), primvars:displayColor
                       (vertex) and, if recorded, primvars:displayOpacity; only living
                       particles, those of cloths and soft bodies left to the mesh
    /World/mesh        UsdGeomMesh of the trajectory's triangles (cloths, soft bodies):
                       static faceVertexIndices, time-sampled points, displayColor

The stage is built in memory (every time sample) and saved once, to a temporary name
renamed into place; Ctrl-C saves the frames so far.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import OptionError
from .frames import living
from .interrupt import Interrupted, shielded
from .paths import atomic_output

INSTALL = "pip install 'taichi_particles[usd]' (or: pip install usd-core)"


def require_pxr():
    """The pxr package, or a one-line OptionError saying how to install it."""
    try:
        from pxr import Usd, UsdGeom, Vt  # noqa: F401  (submodules: `import pxr` alone loads none)
    except ImportError:
        raise OptionError(("--format",), f"usd export needs Pixar's usd-core, which is not installed: {INSTALL}") from None
    import pxr

    return pxr


def time_codes_per_second(t: np.ndarray) -> float:
    """1 / median frame spacing [1/s] (24 for a single frame or equal times)."""
    dt = np.diff(np.asarray(t, np.float64))
    step = float(np.median(dt)) if len(dt) else 0.0
    return 1.0 / step if step > 0 else 24.0


def _vec3(Vt, a):
    return Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(a, np.float32))


def _setup(stage, data, Usd, UsdGeom):
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    rate = time_codes_per_second(data.t)
    stage.SetTimeCodesPerSecond(rate)
    stage.SetFramesPerSecond(rate)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(max(len(data) - 1, 0))
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())


def _mesh(stage, static, UsdGeom, Vt):
    """The Mesh prim and its vertices (global particle indices), or (None, None)."""
    tri = np.asarray(static.get("triangles", np.zeros((0, 3), np.int64)))
    if not tri.size:
        return None, None
    verts = np.unique(tri)
    mesh = UsdGeom.Mesh.Define(stage, "/World/mesh")
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(tri), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.searchsorted(verts, tri).astype(np.int32).ravel()))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)  # cloth: both sides seen
    return mesh, verts


def _add_frame(k, frame, static, points, mesh, verts, Vt, UsdGeom):
    keep = np.asarray(frame["alive"], bool)
    if verts is not None and "mesh_members" in static:
        keep = keep & ~np.asarray(static["mesh_members"], bool)  # drawn as the mesh
    live = living({**frame, "alive": keep}, static)
    x, d = live["points"], live["data"]
    points.GetPointsAttr().Set(_vec3(Vt, x), k)
    points.GetIdsAttr().Set(Vt.Int64Array.FromNumpy(live["ids"].astype(np.int64)), k)
    if "velocity" in d:
        points.GetVelocitiesAttr().Set(_vec3(Vt, d["velocity"]), k)
    radius = np.asarray(d.get("radius", np.full(len(x), 0.05)), np.float32)
    points.GetWidthsAttr().Set(Vt.FloatArray.FromNumpy(2 * radius), k)
    if "color" in d:
        points.GetDisplayColorPrimvar().Set(_vec3(Vt, d["color"]), k)
    if "opacity" in d:
        points.GetDisplayOpacityPrimvar().Set(Vt.FloatArray.FromNumpy(np.asarray(d["opacity"], np.float32)), k)
    if len(x):
        r = float(radius.max())
        points.GetExtentAttr().Set(_vec3(Vt, np.stack([x.min(0) - r, x.max(0) + r])), k)
    if mesh is not None:
        mx = np.asarray(frame["x"])[verts]
        mesh.GetPointsAttr().Set(_vec3(Vt, mx), k)
        mesh.GetExtentAttr().Set(_vec3(Vt, np.stack([mx.min(0), mx.max(0)])), k)
        if k == 0 or "color" in frame:
            color = (frame if "color" in frame else static)["color"]
            mesh.GetDisplayColorPrimvar().Set(_vec3(Vt, np.asarray(color)[verts]), k)


def export_usd(data, out: Path, on_file=None) -> list[Path]:
    """Write out/trajectory.usd from a TrajectoryData; returns [that path]."""
    pxr = require_pxr()
    Usd, UsdGeom, Vt = pxr.Usd, pxr.UsdGeom, pxr.Vt
    path = out / "trajectory.usd"
    stopped = None
    with atomic_output(path) as tmp:
        stage = Usd.Stage.CreateNew(str(tmp))
        _setup(stage, data, Usd, UsdGeom)
        points = UsdGeom.Points.Define(stage, "/World/particles")
        for name in ("Points", "Ids", "Velocities", "Widths", "Extent"):
            getattr(points, f"Create{name}Attr")()
        points.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex)
        if "opacity" in data.frame_keys:
            points.CreateDisplayOpacityPrimvar(UsdGeom.Tokens.vertex)
        mesh, verts = _mesh(stage, data.static, UsdGeom, Vt)
        if mesh is not None:
            mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex)
        try:
            for k, frame in enumerate(data.frames()):
                _add_frame(k, frame, data.static, points, mesh, verts, Vt, UsdGeom)
                if on_file:
                    on_file(k)
        except (Interrupted, KeyboardInterrupt) as err:
            stopped = err  # save what is there, then re-raise
            stage.SetEndTimeCode(max(k - 1, 0))
        with shielded():
            stage.GetRootLayer().Save()
        del stage
    if stopped is not None:
        raise stopped
    return [path]
