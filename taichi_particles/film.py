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
    out, frames, dump = (None if p is None else str(p) for p in (out, frames, dump))
    with warnings.catch_warnings():
        warnings.showwarning = one_line_warnings(where, warnings.showwarning)
        try:
            return run_loaded(scene, where, steps, dump, out, frames, renderer, quiet, each_frame)
        except SceneError as err:
            if not err.file:
                err.file = where
            print(f"error: {err}", file=sys.stderr)
            return BAD_INPUT
