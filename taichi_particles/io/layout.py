"""What a trajectory holds, and the one check both its writers and its reader use.

F frames of N particles.  Per frame (leading axis F in the file):
  t (F,) [s]; x (F, N, 3) [m]; v (F, N, 3) [m/s]; alive (F, N) bool; and any
  extra per-frame array with leading axes (F, N), e.g. color (F, N, 3),
  radius (F, N) [m], age (F, N) [s].
Stored once ("static"; the recording header, header.py):
  color (N, 3) float32 in [0, 1] and radius (N,) [m] (unless per-frame),
  springs (S, 2) particle indices with spring_ks [N/m], spring_kd [N·s/m] and
  spring_rest [m] (S,) (optional), triangles (T, 3) indices (optional, counter-
  clockwise about the front normal) with back_color (T, 3) in [0, 1], the back side's
  colour of each triangle (or (3,) for all; only with triangles), mesh_members (N,)
  bool: the particles of cloths and soft bodies (optional), mass (N,) [kg] (optional), charge (N,) [C] (optional),
  species (N,) int8 indices into species_names (optional: one species),
  ground (K,) heights [m] of horizontal floors, and JSON strings: render (the scene's
  [render] table), colliders and forces (the scene's [[colliders]] and [[forces]] as lists
  of tables, each with its type), collider_shapes (what each collider looks like),
  emitters (how each pool is drawn), flocks (each flock's slots, drawn as cones), box (the simulation box: lo, hi, periodic),
  species_names (the scene's species, sorted), scene (the whole validated scene); a file without
  one of the optional entries reads as having none.
"""
from __future__ import annotations

import json

FRAME_REQUIRED = ("x", "v", "alive")
"""per-frame arrays every trajectory has"""
REQUIRED = ("t", *FRAME_REQUIRED, "color", "radius", "springs")
"""what a file needs (color and radius either static or per-frame)"""
INDEX_ARRAYS = {"springs": 2, "triangles": 3}
"""static arrays of particle indices, and their row length"""
META = ("t", "frame_keys")
"""entries that are neither a frame array nor static data"""


def _shape(a) -> tuple:
    return tuple(int(d) for d in a.shape)


def layout_problem(t, frames: dict, static: dict) -> str | None:
    """The first way the arrays disagree with the layout, as one line, or None.

    Args:
        t: the times, (F,) (anything with .shape), or None if the file has none.
        frames: name → array-like (F, N, ...) of the per-frame arrays (only
            .shape and .dtype are read, so h5py datasets are not loaded).
        static: name → numpy array of the static entries (index arrays are read).
    """
    present = set(frames) | set(static) | ({"t"} if t is not None else set())
    missing = [k for k in REQUIRED if k not in present]
    if missing:
        return f"missing {', '.join(missing)}"
    for k in FRAME_REQUIRED:
        if k not in frames:
            return f"{k} is stored once, expected one per frame"
    x = frames["x"]
    if len(x.shape) != 3 or x.shape[2] != 3 or x.dtype.kind != "f":
        return f"x has shape {_shape(x)} ({x.dtype}), expected (frames, particles, 3) floats"
    f, n = _shape(x)[:2]
    if _shape(t) != (f,):
        return f"t has shape {_shape(t)} for {f} frames, expected ({f},)"
    if t.dtype.kind not in "fiu":
        return f"t has dtype {t.dtype}, expected times in seconds (numbers)"
    if _shape(frames["v"]) != (f, n, 3):
        return f"v has shape {_shape(frames['v'])}, expected x's {(f, n, 3)}"
    alive = frames["alive"]
    if _shape(alive) != (f, n) or alive.dtype != bool:
        return f"alive has shape {_shape(alive)} ({alive.dtype}), expected ({f}, {n}) bool"
    for k, a in frames.items():
        if _shape(a)[:2] != (f, n):
            return f"{k} has shape {_shape(a)}, expected {f} frames of {n} particles ({f}, {n}, ...)"
    expect = {"color": (n, 3), "radius": (n,)}
    for k, shape in expect.items():
        if k in frames and _shape(frames[k]) != (f, *shape):
            return f"{k} has shape {_shape(frames[k])} for {n} particles, expected {(f, *shape)}"
        if k in static and _shape(static[k]) != shape:
            return f"{k} has shape {_shape(static[k])} for {n} particles, expected {shape}"
    for k, width in INDEX_ARRAYS.items():
        if k not in static:
            continue
        a = static[k]
        if a.ndim != 2 or a.shape[1] != width or (a.size and a.dtype.kind not in "iu"):
            return f"{k} has shape {_shape(a)} ({a.dtype}), expected (count, {width}) integers"
        if a.size and (a.min() < 0 or a.max() >= n):
            bad = int(a.min()) if a.min() < 0 else int(a.max())
            return f"{k} refer to particle {bad}, but there are {n} particles (0 to {n - 1})"
    if "back_color" in static:
        if "triangles" not in static:
            return "back_color without triangles (it is the back-side colour of each triangle)"
        back, count = static["back_color"], len(static["triangles"])
        if _shape(back) not in ((count, 3), (3,)) or back.dtype.kind != "f":
            return f"back_color has shape {_shape(back)} ({back.dtype}), expected ({count}, 3) floats for {count} triangles"
    if "mesh_members" in static:
        members = static["mesh_members"]
        if _shape(members) != (n,) or members.dtype != bool:
            return f"mesh_members has shape {_shape(members)} ({members.dtype}), expected ({n},) bool"
    if "ground" in static and static["ground"].ndim != 1:
        return f"ground has shape {_shape(static['ground'])}, expected (count,) heights"
    for k in ("ground", "mass", "charge", "spring_ks", "spring_kd", "spring_rest"):
        if k in static and static[k].size and static[k].dtype.kind not in "fiu":
            return f"{k} has dtype {static[k].dtype}, expected numbers"
    if "render" in static:
        try:
            render = json.loads(str(static["render"]))
        except ValueError:
            render = None
        if not isinstance(render, dict):
            return "render is not a JSON table"
    if "colliders" in static:
        try:
            colliders = json.loads(str(static["colliders"]))
        except ValueError:
            colliders = None
        if not isinstance(colliders, list) or not all(isinstance(c, dict) and "type" in c for c in colliders):
            return "colliders is not a JSON list of collider tables (each with a type)"
    return None
