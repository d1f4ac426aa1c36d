"""`taichi-particles bench render`: ms per frame per renderer and particle count (opaque
balls), the cost of 100k additive particles (discs, and streaks as sparks draw them), of
the software renderer's shading (a floor, its shadows, 2× supersampling), and
the share of the demo's run time spent rendering."""
import contextlib
import io
import tempfile
import time
from pathlib import Path

from ... import runtime
from . import git_revision, machine_line, write_result

ADDITIVE_N = 100_000
"""particles of the additive cases (issue 9: the render cost of 100k additive particles)"""
SHADING = ((False, 1), (True, 1), (False, 2), (True, 2))
"""(shadows, aa) of the shading cases, opaque balls over a floor (issue 10: 100k with shadows and aa 2 ≤ 60 ms)"""
TRAILS_N = (10_000, 100_000, 1_000_000)
"""particles of the trails rows (issue 10: trails = 30 at 10k, 100k and 1M)"""
TRAILS_BIG, TRAILS_BIG_REPEATS = 1_000_000, 2
"""from this many particles the trails rows time only this many warm frames (30M segments: seconds each)"""


def demo_share() -> dict:
    """Run the bundled demo to an MP4 with the software renderer; split its time."""
    from ...app.demos import bundled_scene
    from ...app.run import open_movie
    from ...engine.simulation import Simulation
    from ...render.look import look_for_simulation
    from ...render.movie import steps_per_frame
    from ...scene import load_scene

    scene = load_scene(bundled_scene("bouncing_balls"))
    sim = Simulation(scene)
    spf = steps_per_frame(scene.render, sim.dt)
    with tempfile.TemporaryDirectory() as tmp:
        with contextlib.redirect_stdout(io.StringIO()):
            movie = open_movie(look_for_simulation(sim), [str(Path(tmp) / "demo.mp4")], "software", True, "demo")
        t0 = time.perf_counter()
        with movie:
            sim.run(every=spf, keep_every=0, on_frame=lambda step, frame: movie.add(frame))
        wall = time.perf_counter() - t0
    return {"frames": movie.frames, "wall_s": wall, "render_s": movie.render_s, "write_s": movie.write_s,
            "compile_s": sim.stats.compile_s,
            "step_s": sim.stats.step_s, "particles": sim.state.n, "steps": sim.step_count}


def table(rows: list[dict]) -> str:
    lines = ["| renderer | drawn as | particles | size | ms/frame (median) | first frame (JIT) ms |",
             "|---|---|---:|---|---:|---:|"]
    for r in rows:
        size = f"{r['width']}×{r['height']}"
        head = f"| {r['renderer']} | {r.get('drawn', 'opaque')} | {r['n']:,} | {size}"
        if r["status"] != "ok":
            lines.append(f"{head} | skipped: {r['note']} | |")
        else:
            lines.append(f"{head} | {r['median_ms']:.1f} | {r['first_ms']:.0f} |")
    return "\n".join(lines)


def main(args) -> int:
    from .render_timing import bench_render, bench_trails

    runtime.init("cpu")
    sizes = tuple(int(s) for s in args.sizes.split(","))
    rows = bench_render(sizes=sizes, width=args.width, height=args.height, repeats=args.repeats)
    for streaks in (False, True):  # 100k additive particles: soft discs (fire), streaks (sparks)
        rows += bench_render(sizes=(ADDITIVE_N,), width=args.width, height=args.height, repeats=args.repeats,
                             blend="additive", streaks=streaks)
    for n in TRAILS_N:  # [render] trails = 30
        rows += bench_trails(sizes=(n,), width=args.width, height=args.height,
                             repeats=min(args.repeats, TRAILS_BIG_REPEATS) if n >= TRAILS_BIG else args.repeats)
    for shadows, aa in SHADING:  # software only: GGUI has neither
        rows += bench_render(sizes=sizes, width=args.width, height=args.height, repeats=args.repeats,
                             renderers=("software",), ground=True, shadows=shadows, aa=aa)
    share = demo_share()
    text = (f"Rendering, median of up to {args.repeats} warm frames (git {git_revision()}; {machine_line()}); "
            f"additive: alpha 0.3, streaks 5 cm long:\n\n"
            f"{table(rows)}\n\nDemo `bouncing_balls` ({share['particles']} particles, {share['steps']} steps, "
            f"{share['frames']} frames of 1280×720 to MP4, software renderer): {share['wall_s']:.2f} s in all; "
            f"drawing {share['render_s']:.2f} s ({100 * share['render_s'] / share['wall_s']:.0f}%, first frame's JIT "
            f"included), H.264 encoding {share['write_s']:.2f} s ({100 * share['write_s'] / share['wall_s']:.0f}%), "
            f"stepping {share['step_s']:.2f} s, compiling the step kernel {share['compile_s']:.2f} s.\n")
    write_result(args.out, "render.md", text)
    return 0
