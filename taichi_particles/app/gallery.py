"""The gallery (docs/gallery.md, the README's stills): one still per demo, `taichi-particles demo --stills docs/gallery`.

Each demo runs at its full size into a temporary folder of PNG frames (the same pictures
as its video); the frame a fraction STILL through the run (a module constant of the
script, default 1: the last frame) is scaled down to 480 × 270 (Lanczos, which also
smooths the edges) and saved as DIR/NAME.png, a palette PNG of a few tens of kB.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from ..errors import OutputPathError
from .demos import bundled_scene, bundled_scenes, demo_scripts, load_script, script_argv, unknown

SIZE = (480, 270)
"""width, height [pixels] of a still"""


def pick(frames: list[Path], fraction: float) -> Path:
    """The frame `fraction` (0 … 1) of the way through `frames` (sorted by name)."""
    return frames[round(min(max(fraction, 0.0), 1.0) * (len(frames) - 1))]


def save_still(frame: Path, target: Path, size=SIZE) -> int:
    """Scale `frame` to `size` and write it to `target` as an optimised palette PNG; returns its bytes."""
    from PIL import Image

    image = Image.open(frame).convert("RGB").resize(size, Image.LANCZOS)
    image.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(target, optimize=True)
    return target.stat().st_size


def render_frames(name: str, folder: Path, renderer=None) -> tuple[int, float]:
    """Run demo `name` at full size with its PNG frames into `folder`; returns (exit status, STILL)."""
    from .run import run_scene

    if name in (demo_scripts() or ()):
        module = load_script(name)
        argv = script_argv(out=folder / "video.mp4", frames=folder / "frames", renderer=renderer, quiet=True)
        return module.main(argv), float(getattr(module, "STILL", 1.0))
    status = run_scene(bundled_scene(name), (), None, None, None, str(folder / "frames"), renderer, True)
    return status, 1.0


def make_stills(target, names=None, renderer=None, quiet=False) -> int:
    """One still per demo (every demo, or `names`) into the folder `target`; returns the exit status."""
    every = sorted(set(demo_scripts() or ()) | set(bundled_scenes()))
    names = list(names or every)
    for name in names:
        if name not in every:
            raise unknown(name)
    target = Path(target)
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputPathError(("--stills",), f"cannot make the folder {target}: {err.strerror}") from None
    for name in names:
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix=f"still_{name}_") as tmp:
            status, fraction = render_frames(name, Path(tmp), renderer)
            frames = sorted((Path(tmp) / "frames").glob("*.png"))
            if status or not frames:
                print(f"error: {name}: the demo ended with status {status}; no still written", file=sys.stderr)
                return status or 1
            size = save_still(pick(frames, fraction), target / f"{name}.png")
        if not quiet:
            print(f"{target / (name + '.png')}: {size / 1024:.0f} KB, frame {fraction:.2f} of the run "
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
    return 0
