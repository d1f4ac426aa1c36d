"""Is GGUI usable here?  Checked in a subprocess, because a broken Vulkan set-up can
crash or hang the process that creates a GGUI window; and choosing a renderer.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys

from .base import Renderer

PROBE_TIMEOUT_S = 60.0
_cache: dict[str, dict] = {}

# Runs in a fresh interpreter: one red particle in the upper left of a 64x48
# offscreen window must come back in the upper-left quadrant after the same
# normalisation GGUIRenderer applies.
_PROBE_CODE = r"""
import json, sys
import numpy as np
import taichi as ti
ti.init(arch=getattr(ti, sys.argv[1]), log_level=ti.TRACE, offline_cache=False)
from taichi_particles.render.ggui import to_rgb8
w, h = 64, 48
win = ti.ui.Window("probe", (w, h), show_window=False, vsync=False)
canvas, scene, cam = win.get_canvas(), win.get_scene(), ti.ui.Camera()
cam.position(0.0, 0.0, 3.0); cam.lookat(0.0, 0.0, 0.0); cam.up(0.0, 1.0, 0.0); cam.fov(45.0)
scene.set_camera(cam)
scene.ambient_light((1.0, 1.0, 1.0))
p = ti.Vector.field(3, ti.f32, 1)
p.from_numpy(np.array([[-0.8, 0.4, 0.0]], np.float32))
scene.particles(p, radius=0.15, color=(1.0, 0.0, 0.0))
canvas.set_background_color((0.0, 0.0, 0.0))
canvas.scene(scene)
raw = win.get_image_buffer_as_numpy()
img = to_rgb8(raw, w, h)
red = (img[..., 0] > 128) & (img[..., 1] < 64)
ys, xs = np.nonzero(red)
ok = bool(red.sum() > 4 and ys.mean() < h / 2 and xs.mean() < w / 2)
print("PROBE_RESULT " + json.dumps(dict(ok=ok, raw_shape=list(raw.shape), raw_dtype=str(raw.dtype),
      red_pixels=int(red.sum()), reason="" if ok else "image read back but the test particle is misplaced")))
"""

from ..runtime import SOFTWARE_VULKAN as _SOFTWARE_VULKAN  # noqa: E402


def probe_info(arch: str | None = None, timeout: float = PROBE_TIMEOUT_S, refresh: bool = False) -> dict:
    """Try a GGUI offscreen render in a subprocess (cached per arch for this process).

    Args:
        arch: Taichi arch the subprocess initialises with; default: the arch of
            ``taichi_particles.runtime`` if initialised, else "cpu".
        timeout: seconds before the attempt counts as hung.

    Returns:
        dict with ``ok`` (bool), ``reason`` (str, empty when ok), ``device``
        (Vulkan device name or None), ``software_vulkan`` (bool: a CPU
        implementation such as llvmpipe), ``arch`` and, when it ran, ``raw_shape``.
    """
    if arch is None:
        from .. import runtime

        arch = runtime._arch or "cpu"
    if arch in _cache and not refresh:
        return _cache[arch]
    info = dict(ok=False, reason="", device=None, software_vulkan=False, arch=arch)
    # the child imports this package even when it is run from a source tree, not installed
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env = dict(os.environ, PYTHONUNBUFFERED="1",
               PYTHONPATH=os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p))
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE_CODE, arch], capture_output=True, text=True,
                              timeout=timeout, env=env)
        out = proc.stdout + proc.stderr
        m = re.search(r'Vulkan Device "([^"]+)"', out) or re.search(r"Found Vulkan Device \d+ \(([^)]*\)?)\)", out)
        if m:
            info["device"] = m.group(1)
        res = re.search(r"^PROBE_RESULT (\{.*\})$", proc.stdout, re.M)
        if res:
            info.update(json.loads(res.group(1)))
        else:
            tail = [ln for ln in out.strip().splitlines() if not re.match(r"\[[TDI] \d", ln)][-1:]
            info["reason"] = f"GGUI probe exited with code {proc.returncode}: " + "".join(tail).strip()
    except subprocess.TimeoutExpired:
        info["reason"] = f"GGUI probe hung for more than {timeout:.0f} s"
    except OSError as e:
        info["reason"] = f"GGUI probe could not start: {e}"
    dev = (info["device"] or "").lower()
    info["software_vulkan"] = any(s in dev for s in _SOFTWARE_VULKAN)
    _cache[arch] = info
    return info


def vulkan_available() -> bool:
    """True when a GGUI offscreen window can be created and read back here (see :func:`probe_info`)."""
    return bool(probe_info()["ok"])


def make_renderer(kind: str = "auto", width: int = 1280, height: int = 720, shadows: bool = False, aa: int = 1,
                  motion_blur_s: float = 0.0) -> tuple[Renderer, str]:
    """Create a renderer; returns ``(renderer, chosen_name)``.

    shadows, aa: the software renderer's soft ground shadows and supersampling
    (GGUI has neither and ignores them); motion_blur_s: shutter time [s] of the
    balls' motion tails (both renderers; see ``Renderer.particles``), 0 for none.

    kind: "software", "ggui" (RuntimeError when the probe fails) or "auto":
    GGUI when the probe passes on a hardware Vulkan device, else the software
    renderer — on a CPU Vulkan (llvmpipe) GGUI is 8-17x slower than the
    software renderer.
    """
    if kind not in ("auto", "ggui", "software"):
        raise ValueError(f"renderer kind must be 'auto', 'ggui' or 'software', got {kind!r}")
    if kind == "auto":
        info = probe_info()
        kind = "ggui" if info["ok"] and not info["software_vulkan"] else "software"
    if kind == "ggui":
        info = probe_info()
        if not info["ok"]:
            raise RuntimeError(f"GGUI renderer unavailable: {info['reason']}")
        from .ggui import GGUIRenderer

        renderer = GGUIRenderer(width, height)
        renderer.motion_blur_s = float(motion_blur_s)
        return renderer, "ggui"
    from .software import SoftwareRenderer

    renderer = SoftwareRenderer(width, height, shadows=shadows, aa=aa)
    renderer.motion_blur_s = float(motion_blur_s)
    return renderer, "software"
