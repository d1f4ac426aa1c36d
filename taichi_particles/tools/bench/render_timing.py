"""Rendering benchmark: milliseconds per frame against particle count, per renderer and
way of drawing (opaque lit balls; additive discs; additive streaks)."""
from __future__ import annotations

import statistics
import time

import numpy as np

from ...render.camera import auto_frame


def bench_scene(n: int, seed: int = 0):
    """A cube of side 2 m filled with n random particles whose radius shrinks like
    n^(-1/3) (diameter ≈ 0.6 × mean spacing), so the picture stays similarly full.

    Returns positions (n, 3) f32 [m], colours (n, 3) f32, radii (n,) f32 [m].
    """
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-1.0, 1.0, (n, 3)).astype(np.float32)
    col = rng.uniform(0.2, 1.0, (n, 3)).astype(np.float32)
    rad = np.full(n, 0.6 / max(n, 1) ** (1.0 / 3.0), np.float32)
    return pos, col, rad


TRANSPARENT_ALPHA = 0.3
"""alpha of the transparent particles timed (a fire's sparks' intensity)"""
STREAK_SPEED, STREAK_S = 1.0, 0.05
"""the streaks' speed [m/s] and streak time [s]: each 5 cm long, about 4 radii at 100k particles"""


def _frame(renderer, camera, pos, col, rad, ground: bool, blend: str = "opaque", tails=None):
    renderer.begin_frame(camera)
    if ground:
        renderer.ground(height=-1.0, tile=0.5)
    if tails is not None:
        renderer.streaks(tails, pos, col, rad, blend=blend, alpha=TRANSPARENT_ALPHA)
    elif blend == "opaque":
        renderer.particles(pos, col, rad)
    else:
        renderer.particles(pos, col, rad, blend=blend, alpha=TRANSPARENT_ALPHA)
    return renderer.end_frame()


def streak_tails(pos: np.ndarray, seed: int = 1) -> np.ndarray:
    """Tails x − v·STREAK_S [m] (n, 3) f32 of streaks ending at pos, v random of STREAK_SPEED [m/s]."""
    v = np.random.default_rng(seed).normal(size=pos.shape)
    v *= STREAK_SPEED / np.linalg.norm(v, axis=1, keepdims=True)
    return (pos - v * STREAK_S).astype(np.float32)


def bench_render(sizes=(10_000, 100_000, 1_000_000), width: int = 1280, height: int = 720,
                 renderers=("software", "ggui"), repeats: int = 5, ground: bool = False,
                 max_seconds_per_case: float = 30.0, blend: str = "opaque", streaks: bool = False,
                 shadows: bool = False, aa: int = 1) -> list[dict]:
    """Time full frames (begin_frame … end_frame, numpy image out) of :func:`bench_scene`.

    The particles are drawn with ``blend`` ("opaque": lit balls; "additive" or "alpha":
    soft discs at alpha TRANSPARENT_ALPHA), as streaks (:func:`streak_tails` → x) when
    ``streaks``; with the software renderer's ``shadows`` (on the ground, so ``ground``
    should be on) and supersampling ``aa``.

    Each renderer is created once at ``width`` x ``height``; for every size the
    first frame (JIT compilation, buffer growth) is reported apart, then the
    median of up to ``repeats`` warm frames (fewer when a case would exceed
    ``max_seconds_per_case``).  A renderer that cannot run here (GGUI without
    Vulkan) gives rows with ``status`` "skipped" and the reason.

    Returns:
        one dict per (renderer, n): renderer, n, drawn ("opaque", "additive",
        "additive streaks", ...), width, height, first_ms, median_ms, min_ms,
        frames (warm frames timed), status ("ok" | "skipped"), note.
    """
    from ...render.probe import make_renderer

    drawn = blend + (" streaks" if streaks else "") + (" + floor" if ground else "") + \
        (" + shadows" if shadows else "") + (f" + aa {aa}" if aa > 1 else "")
    rows = []
    for name in renderers:
        try:
            renderer, _ = make_renderer(name, width, height, shadows=shadows, aa=aa)
        except (RuntimeError, ValueError) as e:
            rows += [dict(renderer=name, n=int(n), drawn=drawn, width=width, height=height, first_ms=None,
                          median_ms=None, min_ms=None, frames=0, status="skipped", note=str(e)) for n in sizes]
            continue
        with renderer:
            for n in sizes:
                pos, col, rad = bench_scene(int(n))
                camera = auto_frame(pos, width / height)
                how = dict(blend=blend, tails=streak_tails(pos) if streaks else None)
                t0 = time.perf_counter()
                _frame(renderer, camera, pos, col, rad, ground, **how)
                first = time.perf_counter() - t0
                times = []
                budget = time.perf_counter() + max_seconds_per_case
                while len(times) < max(1, repeats) and (not times or time.perf_counter() < budget):
                    t0 = time.perf_counter()
                    _frame(renderer, camera, pos, col, rad, ground, **how)
                    times.append(time.perf_counter() - t0)
                rows.append(dict(renderer=name, n=int(n), drawn=drawn, width=width, height=height, first_ms=1e3 * first,
                                 median_ms=1e3 * statistics.median(times), min_ms=1e3 * min(times),
                                 frames=len(times), status="ok", note=""))
    return rows


TRAIL_FRAMES = 30
"""frames of trail per particle timed ([render] trails = 30)"""


def bench_trails(sizes=(10_000, 100_000), width: int = 1280, height: int = 720, renderer_name: str = "software",
                 repeats: int = 5, trails: int = TRAIL_FRAMES) -> list[dict]:
    """Time frames of :func:`bench_scene`'s opaque balls with ``trails`` frames of trail each
    (overlays.Overlays: the ring filled first, the particles moving at STREAK_SPEED [m/s],
    frames 1/30 s apart; each frame pushes its positions and draws N · trails segments in one
    ``lines`` call). Rows as :func:`bench_render`'s, drawn "opaque + trails 30"."""
    from ...render.overlays import Overlays
    from ...render.probe import make_renderer
    from ...scene.schema import RenderSpec

    drawn = f"opaque + trails {trails}"
    spec = RenderSpec(width=width, height=height, trails=trails)
    rows = []
    renderer, _ = make_renderer(renderer_name, width, height)
    with renderer:
        for n in sizes:
            pos, col, rad = bench_scene(int(n))
            step = (pos - streak_tails(pos)) / STREAK_S / 30.0  # v · (1/30 s) [m]
            camera = auto_frame(pos, width / height)
            overlays, alive = Overlays(spec, int(n)), np.ones(int(n), bool)
            times = []
            for k in range(trails + 1 + max(1, repeats)):
                x = pos + step * (k - trails)
                t0 = time.perf_counter()
                renderer.begin_frame(camera)
                renderer.particles(x, col, rad)
                overlays.draw_scene(renderer, {"x": x}, alive, col, (0.1, 0.1, 0.12))
                renderer.end_frame()
                overlays.advance()
                times.append(time.perf_counter() - t0)
            warm = times[trails + 1:]  # the ring is full: every frame draws n · trails segments
            rows.append(dict(renderer=renderer_name, n=int(n), drawn=drawn, width=width, height=height,
                             first_ms=1e3 * times[0], median_ms=1e3 * statistics.median(warm),
                             min_ms=1e3 * min(warm), frames=len(warm), status="ok", note=""))
    return rows


def format_rows(rows: list[dict]) -> str:
    """Plain-text table of :func:`bench_render` rows."""
    lines = [f"{'renderer':<9} {'drawn':<28} {'N':>9} {'size':>10} {'first ms':>9} {'median ms':>10} "
             f"{'min ms':>8} {'frames':>6}"]
    for r in rows:
        size = f"{r['width']}x{r['height']}"
        head = f"{r['renderer']:<9} {r.get('drawn', 'opaque'):<28} {r['n']:>9} {size:>10}"
        if r["status"] != "ok":
            lines.append(f"{head}  skipped: {r['note']}")
            continue
        lines.append(f"{head} {r['first_ms']:>9.1f} {r['median_ms']:>10.1f} {r['min_ms']:>8.1f} {r['frames']:>6}")
    return "\n".join(lines)
