"""Filming a scene from a script: what `taichi-particles run --out` does, for Python.

    status = film(scene, "out/cloth.mp4")            # 0 on success, as the command's exit status
    film(scene, "out/flag.mp4", each_frame=gusts)    # gusts(sim) tunes parameters between frames

Bad input (a SceneError) prints one line, `error: ...`, and returns 2; a watchdog
stop returns 3, an output fault 4, an interruption 130 (Ctrl-C) or 143 (SIGTERM),
each with the frames written so far kept (jobs.py).
"""
from __future__ import annotations

import sys
import warnings

from .errors import SceneError

BAD_INPUT = 2
SMALL_VIDEO = (320, 180, 24)
"""width, height [pixels] and fps of a demo's --small video (full size: the [render] defaults)"""


def film(scene, out=None, *, frames=None, dump=None, steps=None, each_frame=None, renderer=None,
         quiet=False, where: str | None = None) -> int:
    """Simulate `scene` (a Scene) and write a video `out` (.mp4 / .gif), PNG `frames` (a
    folder) and a trajectory `dump` (.npz / .h5), at the scene's [render] fps. `steps`
    overrides the scene's; `each_frame(sim)` runs after each movie frame (the run is then
    tunable, else every parameter is compiled in). `where` names the run in messages
    (default: the script's name). Returns the exit status."""
    from .jobs import run_loaded
    from .cli import one_line_warnings

    where = where or (sys.argv[0] or "film")
    out, frames, dump = (None if path is None else str(path) for path in (out, frames, dump))
    with warnings.catch_warnings():
        warnings.showwarning = one_line_warnings(where, warnings.showwarning)
        try:
            return run_loaded(scene, where, steps, dump, out, frames, renderer, quiet, each_frame)
        except SceneError as err:
            if not err.file:
                err.file = where
            print(f"error: {err}", file=sys.stderr)
            return BAD_INPUT


def demo_main(build, name: str, argv=None, each_frame=None) -> int:
    """The command line every script in demos/ shares: `python demos/NAME.py [--out VIDEO]
    [--dump TRAJ] [--frames DIR] [--small] [--renderer KIND] [--quiet]`. `build(small)` returns the Scene (`small`: a
    tiny, short version for tests, filmed at SMALL_VIDEO); the video goes to out/NAME.mp4
    unless --out says."""
    import argparse

    parser = argparse.ArgumentParser(prog=f"{name}.py", description=(build.__doc__ or "").strip().split("\n")[0])
    parser.add_argument("--out", default=f"out/{name}.mp4", help="video (.mp4 or .gif); default out/%(prog)s.mp4")
    parser.add_argument("--dump", help="also write the trajectory (.npz or .h5)")
    parser.add_argument("--frames", help="also write every video frame as a PNG into this folder")
    parser.add_argument("--small", action="store_true", help="a tiny, short run (what the tests use)")
    parser.add_argument("--renderer", choices=["auto", "ggui", "software"])
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    args = parser.parse_args(argv)
    try:
        scene = build(small=args.small)
        if args.small:
            scene.render.width, scene.render.height, scene.render.fps = SMALL_VIDEO
    except SceneError as err:
        print(f"error: {name}.py: {err}", file=sys.stderr)
        return BAD_INPUT
    return film(scene, args.out, frames=args.frames, dump=args.dump, each_frame=each_frame, renderer=args.renderer, quiet=args.quiet,
                where=f"{name}.py")
