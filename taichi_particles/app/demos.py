"""The demos: scene files bundled with the package (taichi_particles/scenes/*.toml) and the
scripts in the top-level demos/ folder, for `taichi-particles demo`.

demos/ sits beside the package in a source checkout (`pip install -e .`); a plain install
has the bundled scenes only. A name that is both (campfire) runs the script, which films
the same scene file (with its live tweaks).
"""
from __future__ import annotations

import importlib.util
import re
import sys
from importlib import resources
from pathlib import Path

from ..errors import BAD_INPUT, InputError, OptionError


def bundled_scene(name: str) -> Path:
    return Path(str(resources.files("taichi_particles") / "scenes" / f"{name}.toml"))


def bundled_scenes() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("taichi_particles").joinpath("scenes").iterdir()
                  if p.name.endswith(".toml"))


def demos_folder() -> Path:
    """The top-level demos/ folder: beside the package, Path(taichi_particles.__file__).parents[1] / "demos"."""
    import taichi_particles

    return Path(taichi_particles.__file__).resolve().parents[1] / "demos"


def demo_scripts() -> list[str] | None:
    """Names of the demos/*.py scripts (sorted); None when there is no demos/ folder."""
    folder = demos_folder()
    if not folder.is_dir():
        return None
    return sorted(p.stem for p in folder.glob("*.py") if not p.stem.startswith("_"))


def first_sentence(text: str, limit: int = 110) -> str:
    """The first sentence of a docstring or comment block, on one line, at most `limit` characters."""
    paragraph = re.split(r"\n\s*\n", text.strip(), maxsplit=1)[0]
    line = " ".join(paragraph.split())
    end = re.search(r"[.!?](\s|$)", line)
    line = line[:end.start()] if end else line  # without its full stop
    return line if len(line) <= limit else line[:limit - 1].rstrip() + "…"


def script_summary(name: str) -> str:
    """The first sentence of demos/NAME.py's module docstring (read, not imported)."""
    import ast

    tree = ast.parse((demos_folder() / f"{name}.py").read_text(encoding="utf-8"))
    return first_sentence(ast.get_docstring(tree) or "")


def scene_summary(name: str) -> str:
    """The first sentence of a bundled scene file's leading # comment."""
    lines = []
    for line in bundled_scene(name).read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    return first_sentence("\n".join(lines))


def demo_table() -> list[tuple[str, str, str]]:
    """(name, kind, first sentence) per demo, sorted by name; kind: "script", "scene" or
    "scene + script" (the script wins for `demo NAME`)."""
    scripts, scenes = set(demo_scripts() or ()), set(bundled_scenes())
    rows = []
    for name in sorted(scripts | scenes):
        kind = "scene + script" if name in scripts and name in scenes else "script" if name in scripts else "scene"
        rows.append((name, kind, script_summary(name) if name in scripts else scene_summary(name)))
    return rows


def list_lines() -> list[str]:
    """`demo --list`: one line per demo; a last line when the demos/ folder is missing."""
    rows = demo_table()
    width = max(len(name) for name, _, _ in rows)
    lines = [f"{name:<{width}}  {line}" + (" [scene file]" if kind == "scene" else "") for name, kind, line in rows]
    if demo_scripts() is None:
        lines.append(f"(no demos/ folder at {demos_folder()}: the scripts come with a source checkout, "
                     "pip install -e .)")
    return lines


def unknown(name: str) -> OptionError:
    """The one-line error for a name that is neither a script nor a bundled scene."""
    scenes = ", ".join(bundled_scenes())
    if demo_scripts() is None:
        return OptionError((), f"unknown demo {name!r}: there is no demos/ folder at {demos_folder()} (the demo scripts "
                              f"come with a source checkout, pip install -e .); bundled scenes: {scenes}")
    return OptionError((), f"unknown demo {name!r} (choose from: {', '.join(n for n, _, _ in demo_table())}; "
                          "taichi-particles demo --list describes them)")


def load_script(name: str):
    """Import demos/NAME.py as a module (not run: its `main` is called by the caller)."""
    path = demos_folder() / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"demos_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def script_argv(out=None, dump=None, frames=None, small=False, renderer=None, quiet=False) -> list[str]:
    """The options of `python demos/NAME.py` for these `demo` options."""
    argv = []
    for flag, value in (("--out", out), ("--dump", dump), ("--frames", frames), ("--renderer", renderer)):
        if value:
            argv += [flag, str(value)]
    return argv + (["--small"] if small else []) + (["--quiet"] if quiet else [])


def run_demo(name: str, out=None, overrides=(), dump=None, frames=None, small=False, renderer=None,
             quiet=False) -> int:
    """`taichi-particles demo NAME`: a demos/ script headless (as `python demos/NAME.py` with
    the options passed through), else a bundled scene as `run --out out/NAME.mp4`."""
    from .run import run_scene

    if name in (demo_scripts() or ()):
        if overrides:
            raise OptionError(("--set",), f"demos/{name}.py is a script: --set edits scene files (bundled scenes: "
                                         f"{', '.join(bundled_scenes())}); change the script instead")
        return load_script(name).main(script_argv(out, dump, frames, small, renderer, quiet))
    if name not in bundled_scenes():
        raise unknown(name)
    if small:
        raise OptionError(("--small",), f"{name} is a bundled scene file: --small is for demos/ scripts "
                                       "(shorten a scene with --set simulation.duration=1)")
    return run_scene(bundled_scene(name), overrides, None, dump, out or f"out/{name}.mp4", frames, renderer, quiet)


SMALL_VIDEO = (320, 180, 24)
"""width, height [pixels] and fps of a demo's --small video (full size: the [render] defaults)"""


class FilmedOutputs:
    """What a demo that films itself writes: its video `out`, PNG `frames` and trajectory `dump`,
    checked writable before anything runs (one line, exit 2); `start` opens them, `record` adds a
    filmed state to the trajectory, `write` a picture to the video and frames, `close` ends them."""

    def __init__(self, where: str, out=None, frames=None, dump=None):
        from .run import check_outputs

        check_outputs(where, {"video": (out, ("--out",)), "frames": (frames, ("--frames",)),
                              "trajectory": (dump, ("--dump",))})
        self.paths, self.dump = [path for path in (out, frames) if path], dump
        self.writers, self.trajectory = [], None

    def start(self, sim, fps: float) -> None:
        from ..io import open_writer
        from ..render import FrameWriter

        self.writers = [FrameWriter(path, fps=fps) for path in self.paths]
        self.trajectory = open_writer(self.dump, sim.header_static()) if self.dump else None

    def record(self, t: float, frame: dict) -> None:
        if self.trajectory is not None:
            self.trajectory.add(t, frame)

    def write(self, image) -> None:
        for writer in self.writers:
            writer.write(image)

    def close(self) -> None:
        for writer in self.writers:
            writer.close()
        if self.trajectory is not None:
            self.trajectory.close()


def demo_arguments(name: str, doc: str | None, small: str, argv=None):
    """The options every script in demos/ takes (--out, --dump, --frames, --small, --renderer,
    --quiet), parsed; `small` says what --small runs."""
    import argparse

    parser = argparse.ArgumentParser(prog=f"{name}.py", description=(doc or "").strip().split("\n")[0])
    parser.add_argument("--out", default=f"out/{name}.mp4", help="video (.mp4 or .gif); default out/%(prog)s.mp4")
    parser.add_argument("--dump", help="also write the trajectory (.npz or .h5)")
    parser.add_argument("--frames", help="also write every video frame as a PNG into this folder")
    parser.add_argument("--small", action="store_true", help=small)
    parser.add_argument("--renderer", choices=["auto", "ggui", "software"])
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    return parser.parse_args(argv)


def filmed_demo_main(film, name: str, doc: str | None, small: str, argv=None) -> int:
    """The command line of a demo that films itself (labels and plots drawn into its frames):
    `film(out, small, renderer, frames, dump, quiet)` writes the video; bad input is one line, exit 2."""
    args = demo_arguments(name, doc, small, argv)
    try:
        film(args.out, args.small, args.renderer or "auto", args.frames, args.dump, args.quiet)
    except InputError as err:
        err.file = err.file or f"{name}.py"
        print(f"error: {err}", file=sys.stderr)
        return BAD_INPUT
    return 0


def demo_main(build, name: str, argv=None, each_frame=None) -> int:
    """The command line every script in demos/ shares: `python demos/NAME.py [--out VIDEO]
    [--dump TRAJ] [--frames DIR] [--small] [--renderer KIND] [--quiet]`. `build(small)` returns the Scene (`small`: a
    tiny, short version for tests, filmed at SMALL_VIDEO); the video goes to out/NAME.mp4
    unless --out says."""
    from .run import film

    args = demo_arguments(name, build.__doc__, "a tiny, short run (what the tests use)", argv)
    try:
        scene = build(small=args.small)
        if args.small:
            scene.render.width, scene.render.height, scene.render.fps = SMALL_VIDEO
    except InputError as err:
        print(f"error: {name}.py: {err}", file=sys.stderr)
        return BAD_INPUT
    return film(scene, args.out, frames=args.frames, dump=args.dump, each_frame=each_frame, renderer=args.renderer, quiet=args.quiet,
                where=f"{name}.py")
