"""Rendering benchmark: milliseconds per frame against particle count, per renderer."""
from __future__ import annotations

import statistics
import time

import numpy as np

from .camera import auto_frame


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


def _frame(renderer, camera, pos, col, rad, ground: bool):
    renderer.begin_frame(camera)
    if ground:
        renderer.ground(height=-1.0, tile=0.5)
    renderer.particles(pos, col, rad)
    return renderer.end_frame()


def bench_render(sizes=(10_000, 100_000, 1_000_000), width: int = 1280, height: int = 720,
                 renderers=("software", "ggui"), repeats: int = 5, ground: bool = False,
                 max_seconds_per_case: float = 30.0) -> list[dict]:
    """Time full frames (begin_frame … end_frame, numpy image out) of :func:`bench_scene`.

    Each renderer is created once at ``width`` x ``height``; for every size the
    first frame (JIT compilation, buffer growth) is reported apart, then the
    median of up to ``repeats`` warm frames (fewer when a case would exceed
    ``max_seconds_per_case``).  A renderer that cannot run here (GGUI without
    Vulkan) gives rows with ``status`` "skipped" and the reason.

    Returns:
        one dict per (renderer, n): renderer, n, width, height, first_ms,
        median_ms, min_ms, frames (warm frames timed), status ("ok" | "skipped"), note.
    """
    from .probe import make_renderer

    rows = []
    for name in renderers:
        try:
            renderer, _ = make_renderer(name, width, height)
        except (RuntimeError, ValueError) as e:
            rows += [dict(renderer=name, n=int(n), width=width, height=height, first_ms=None, median_ms=None,
                          min_ms=None, frames=0, status="skipped", note=str(e)) for n in sizes]
            continue
        with renderer:
            for n in sizes:
                pos, col, rad = bench_scene(int(n))
                camera = auto_frame(pos, width / height)
                t0 = time.perf_counter()
                _frame(renderer, camera, pos, col, rad, ground)
                first = time.perf_counter() - t0
                times = []
                budget = time.perf_counter() + max_seconds_per_case
                while len(times) < max(1, repeats) and (not times or time.perf_counter() < budget):
                    t0 = time.perf_counter()
                    _frame(renderer, camera, pos, col, rad, ground)
                    times.append(time.perf_counter() - t0)
                rows.append(dict(renderer=name, n=int(n), width=width, height=height, first_ms=1e3 * first,
                                 median_ms=1e3 * statistics.median(times), min_ms=1e3 * min(times),
                                 frames=len(times), status="ok", note=""))
    return rows


def format_rows(rows: list[dict]) -> str:
    """Plain-text table of :func:`bench_render` rows."""
    lines = [f"{'renderer':<9} {'N':>9} {'size':>10} {'first ms':>9} {'median ms':>10} {'min ms':>8} {'frames':>6}"]
    for r in rows:
        size = f"{r['width']}x{r['height']}"
        if r["status"] != "ok":
            lines.append(f"{r['renderer']:<9} {r['n']:>9} {size:>10}  skipped: {r['note']}")
            continue
        lines.append(f"{r['renderer']:<9} {r['n']:>9} {size:>10} {r['first_ms']:>9.1f} {r['median_ms']:>10.1f} "
                     f"{r['min_ms']:>8.1f} {r['frames']:>6}")
    return "\n".join(lines)
