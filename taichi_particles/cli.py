"""Command line: taichi-particles COMMAND ... (`--help` lists every command: build_parser derives the list).

Exit status: 0 success, 2 bad input (one line naming file, key and problem),
3 the numerical watchdog stopped the run (the good frames are still written),
4 an output could not be written (disk full, I/O error; an earlier file is left as it was),
130 / 143 interrupted by Ctrl-C / SIGTERM (every output is closed with the frames so far).
"""
import argparse
import math
import sys
import warnings

from .errors import BAD_INPUT, InputError, one_line_warnings
from .scene.schema import MAX_STEPS
from .types import I32_MAX


def cmd_run(args) -> int:
    from .app.run import run_scene
    from .app.window import show_scene

    if args.show:
        return show_scene(args.scene, args.set, args.show_frames)
    return run_scene(args.scene, args.set, args.steps, args.dump, args.out, args.frames, args.renderer, args.quiet,
                     camera=args.camera)


def cmd_demo(args) -> int:
    from .app.demos import list_lines, run_demo

    if args.list:
        print("\n".join(list_lines()))
        return 0
    if args.stills:
        from .app.gallery import make_stills

        return make_stills(args.stills, [args.name] if args.name else None, args.renderer, args.quiet)
    return run_demo(args.name or "bouncing_balls", args.out, args.set, args.dump, args.frames, args.small,
                    args.renderer, args.quiet)


def cmd_render(args) -> int:
    from .app.replay import render_trajectory

    return render_trajectory(args.trajectory, args.out, args.frames, args.renderer, args.quiet, speed=args.speed,
                             camera=args.camera, fps=args.fps, width=args.width, height=args.height)


def cmd_check(args) -> int:
    from .app.check import check_scene

    return check_scene(args.scene, args.set)


def cmd_export(args) -> int:
    from .app.export import export_job

    return export_job(args.trajectory, args.format, args.out, args.quiet)


def cmd_plot(args) -> int:
    from .app.plot import plot_trajectory

    return plot_trajectory(args.trajectory, args.what, args.out, args.particles, args.quiet)


def cmd_grade(args) -> int:
    from .tools.grader.__main__ import main as grade

    return grade(args.files)


def cmd_bench(args) -> int:
    from .tools.bench import run_benchmark

    return run_benchmark(args.what, args)


def whole_number(lo: int, hi: int):
    """An argparse type: an integer in [lo, hi]; anything else is a one-line error (exit status 2)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"must be at least {lo}, got {value}")
        if value > hi:
            raise argparse.ArgumentTypeError(f"must be at most {hi}, got {value}")
        return value
    return parse


def positive_number(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def particle_counts(text: str) -> str:
    """An argparse type: comma-separated particle counts, e.g. "10000,100000" (kept as text)."""
    count = whole_number(1, I32_MAX)
    for part in text.split(","):
        count(part)
    return text


def add_common(parser) -> None:
    parser.add_argument("--renderer", choices=["auto", "ggui", "software"],
                        help="auto (default): GGUI on a hardware Vulkan, else the software renderer")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    parser.add_argument("--verbose", action="store_true",
                        help="show Taichi's banner, start-up line and compiler warnings, and why auto chose a renderer")


CAMERA_HELP = ('"follow" (run --out default: the bounds, smoothed), "orbit" (a turntable), or a fixed camera as an '
               "inline TOML table like [render] camera: '{ position = [0, 2, 8], lookat = [0, 1, 0] }'")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="taichi-particles")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="simulate a scene file (TOML or JSON)")
    run.add_argument("scene")
    run.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                     help="override a scene key, e.g. simulation.dt=5e-4 or forces.1.kd=0.3")
    run.add_argument("--dump", metavar="TRAJ.h5|.npz",
                     help="write the trajectory here: .h5 streams frame by frame (flat memory), .npz at the end")
    run.add_argument("--steps", type=whole_number(0, MAX_STEPS), help="number of steps (overrides the scene)")
    run.add_argument("--out", metavar="VIDEO", help="render to a .mp4 or .gif")
    run.add_argument("--frames", metavar="DIR", help="render PNG frames into DIR")
    run.add_argument("--show", action="store_true", help="open an interactive window (needs a display)")
    # close the window after N frames (tests)
    run.add_argument("--show-frames", type=whole_number(0, I32_MAX), help=argparse.SUPPRESS)
    run.add_argument("--camera", metavar="follow|orbit|TABLE", help=CAMERA_HELP)
    add_common(run)
    run.set_defaults(func=cmd_run)

    demo = sub.add_parser("demo", help="run a demo headless (a demos/ script or a bundled scene); --list names them")
    demo.add_argument("name", nargs="?", help="a name from --list (default bouncing_balls)")
    demo.add_argument("--list", action="store_true", help="one line per demo, then exit")
    demo.add_argument("--stills", metavar="DIR", help="run every demo (or NAME) and save one still PNG each into DIR")
    demo.add_argument("--out", metavar="VIDEO", help="output video (default out/NAME.mp4)")
    demo.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="bundled scenes only")
    demo.add_argument("--dump", metavar="TRAJ.h5|.npz", help="also write the trajectory")
    demo.add_argument("--frames", metavar="DIR", help="also write every frame as a PNG into DIR")
    demo.add_argument("--small", action="store_true", help="scripts: their tiny, short version (what the tests run)")
    add_common(demo)
    demo.set_defaults(func=cmd_demo)

    render = sub.add_parser("render", help="render a dumped trajectory without simulating again")
    render.add_argument("trajectory", metavar="TRAJ.h5|.npz")
    render.add_argument("--out", metavar="VIDEO", help="a .mp4 or .gif")
    render.add_argument("--frames", metavar="DIR", help="PNG frames into DIR")
    render.add_argument("--fps", type=positive_number)
    render.add_argument("--width", type=whole_number(16, 8192))
    render.add_argument("--height", type=whole_number(16, 8192))
    render.add_argument("--speed", type=positive_number, default=1.0,
                        help="simulated seconds per second of video (default 1: real time; 0.25: slow motion)")
    render.add_argument("--camera", metavar="follow|orbit|TABLE",
                        help=CAMERA_HELP.replace("run --out default", "per frame") + "; default: every frame's bounds")
    add_common(render)
    render.set_defaults(func=cmd_render)

    export = sub.add_parser("export", help="export a trajectory for ParaView (vtu), Houdini/Blender (ply, usd) or a table (csv)")
    export.add_argument("trajectory", metavar="TRAJ.h5|.npz")
    export.add_argument("--format", required=True, choices=["ply", "obj", "vtu", "csv", "usd"],
                        help="vtu: frame_*.vtu + trajectory.pvd; ply: frame_*.ply; csv: trajectory.csv; usd: trajectory.usd")
    export.add_argument("--out", required=True, metavar="DIR", help="folder for the files (created if needed)")
    export.add_argument("--quiet", action="store_true", help="print nothing on success")
    export.set_defaults(func=cmd_export)

    plot = sub.add_parser("plot", help="plot a trajectory's energy, positions, speeds, temperature, "
                                           "g(r) or mean square displacement (PNG + CSV of the data)")
    plot.add_argument("trajectory", metavar="TRAJ.h5|.npz")
    plot.add_argument("what", choices=["energy", "position", "speed", "temperature", "pressure", "rdf", "msd"])
    plot.add_argument("--particles", metavar="I,J", help="position, speed: particle indices (default the first 3)")
    plot.add_argument("--out", required=True, metavar="FIG.png", help="the figure (.png, .pdf, .svg); its data goes to FIG.csv")
    plot.add_argument("--quiet", action="store_true", help="print nothing on success")
    plot.set_defaults(func=cmd_plot)

    check = sub.add_parser("check", help="estimate ω_max and the largest stable dt for a scene's integrator")
    check.add_argument("scene")
    check.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    check.set_defaults(func=cmd_check)

    grade = sub.add_parser("grade", help="the classroom checker: your own force, integrator (a .py file) or cloth "
                                         "scene (.toml); exit 0 when every check passes, 1 when one fails")
    grade.add_argument("files", nargs="+", metavar="FILE")
    grade.set_defaults(func=cmd_grade)

    from .tools.sweep.command import add_parser as add_sweep

    add_sweep(sub, whole_number, add_common, MAX_STEPS, I32_MAX)  # taichi-particles sweep (sweep/command.py)
    from .tools.tune.command import add_parser as add_tune

    add_tune(sub, whole_number, add_common, MAX_STEPS, I32_MAX)  # taichi-particles tune (tune/command.py)

    bench = sub.add_parser("bench", help="benchmarks (results as Markdown tables)")
    bench.add_argument("what", choices=["core", "render", "accuracy", "stability", "memory", "cloth", "implicit", "emitters", "export",
                                          "sweep", "md", "nbody", "flock", "water", "tune"])
    bench.add_argument("--quick", action="store_true", help="accuracy, stability, implicit: a reduced sweep")
    bench.add_argument("--particles", type=whole_number(1, I32_MAX),
                       help="core: particle count (default 1,000,000); memory: (default 100,000); emitters: pool slots (default 1,000,000)")
    bench.add_argument("--steps", type=whole_number(1, MAX_STEPS),
                       help="core: steps per timed run (default 100); memory: steps, one frame each (default 1000); emitters: (default 20)")
    bench.add_argument("--repeats", type=whole_number(1, I32_MAX), default=7, help="timed runs (median reported)")
    bench.add_argument("--sizes", type=particle_counts, default="10000,100000,1000000", help="render: particle counts")
    bench.add_argument("--width", type=whole_number(16, 8192), default=1280, help="render: image width")
    bench.add_argument("--height", type=whole_number(16, 8192), default=720, help="render: image height")
    bench.add_argument("--dims", type=particle_counts, help="cloth: grid sizes (default 32,64,128,256); implicit: (default 16,32,64)")
    bench.add_argument("--out", default="bench_results", help="folder for the result files")
    bench.set_defaults(func=cmd_bench)
    # every command, from the subparsers themselves (a command added above is listed without an edit here)
    parser.description = "Command line: taichi-particles " + " | ".join(sub.choices) + "."
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)  # bad arguments: argparse prints usage and exits with status 2
    from .runtime import set_verbose

    set_verbose(getattr(args, "verbose", False))
    with warnings.catch_warnings():
        warnings.showwarning = one_line_warnings(getattr(args, "scene", None), warnings.showwarning)
        try:
            return args.func(args)
        except InputError as err:
            if err.file is None and getattr(args, "scene", None):
                err.file = str(args.scene)  # e.g. too big for memory: found while building, after loading
            print(f"error: {err}", file=sys.stderr)
            return BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
