"""`taichi-particles sweep`: the command's options and its report (runner.run_sweep does the work)."""
from __future__ import annotations

import argparse
import sys

from ...errors import OptionError

SWEEP_HELP = "run a scene over a grid of parameter values: manifest (sweep.csv), contact-sheet video, plot"


def tile_size(text: str) -> tuple[int, int]:
    """An argparse type: "WxH" in pixels, each 16 to 4096, e.g. "320x180"."""
    try:
        w, h = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT in pixels, e.g. 320x180, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise argparse.ArgumentTypeError(f"each side must be 16 to 4096 pixels, got {text!r}")
    return w, h


def add_parser(sub, whole_number, add_common, max_steps: int, i32_max: int):
    """The `sweep` subcommand (cli.py calls this)."""
    from .metrics import METRICS, ON_REQUEST

    sweep = sub.add_parser("sweep", help=SWEEP_HELP)
    sweep.add_argument("scene")
    sweep.add_argument("--grid", action="append", required=True, metavar="PATH=V1,V2,...",
                       help="a swept key and its values, e.g. forces.1.kd=0,0.1,0.5 (repeat for more keys: "
                            "every combination runs)")
    sweep.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="a fixed override, as in run")
    sweep.add_argument("--metric", action="append", metavar="NAME",
                       help=f"measured and written to the manifest (repeat or comma-separate; default all: "
                            f"{', '.join(METRICS)}; also {', '.join(ON_REQUEST)}); the plot shows the first given, by default one that differs "
                            f"between the runs, chosen for the scene: final_alive with emitters, max_height "
                            f"under gravity, else final_energy")
    sweep.add_argument("--out", default="sweep", metavar="DIR", help="folder for sweep.csv, sheet.mp4 and the plot")
    sweep.add_argument("--steps", type=whole_number(0, max_steps), help="steps per run (default: the scene's)")
    sweep.add_argument("--every", type=whole_number(1, i32_max),
                       help="steps between the frames the metrics read (default: one per video frame)")
    sweep.add_argument("--tile", type=tile_size, default=(320, 180), metavar="WxH", help="sheet tile size (320x180)")
    sweep.add_argument("--no-sheet", action="store_true", help="render nothing (no sheet.mp4)")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=whole_number(1, 1024), default=1, help="run on N local processes")
    where.add_argument("--ray", metavar="ADDRESS", help='run on the Ray cluster at ADDRESS ("auto": the local one)')
    add_common(sweep)
    sweep.set_defaults(func=sweep_job)
    return sweep


def metric_names(args) -> list[str] | None:
    """The names of the `--metric A,B` options (None: the defaults); `--ray` checked to be usable
    (sweep and tune share both options)."""
    if args.ray:
        try:
            import ray  # noqa: F401
        except ImportError:
            raise OptionError(("--ray",), "needs Ray: pip install 'taichi_particles[ray]'") from None
    return [n.strip() for option in args.metric or [] for n in option.split(",") if n.strip()] or None


def unreachable(args, err: ConnectionError) -> OptionError:
    """The one line for a Ray cluster that `--ray ADDRESS` does not reach."""
    return OptionError(("--ray",), f"cannot reach the Ray cluster at {args.ray}: {str(err).splitlines()[0]}")


def sweep_job(args) -> int:
    """Run the sweep the options describe; print what it wrote. Exit status 0 (blown-up runs
    are rows of the manifest), 2 bad input, 130 / 143 interrupted (manifest of the runs done)."""
    from .runner import run_sweep

    names = metric_names(args)
    try:
        sweep = run_sweep(args.scene, args.grid, args.out, steps=args.steps, metric_names=names, jobs=args.jobs,
                          ray_address=args.ray, overrides=args.set, every=args.every,
                          tile=None if args.no_sheet else args.tile, renderer=args.renderer or "software",
                          quiet=args.quiet)
    except ConnectionError as err:
        raise unreachable(args, err) from None
    st = sweep.stats
    if sweep.status:
        print(f"{args.scene}: interrupted after {st.runs} run{'s' * (st.runs != 1)}; {sweep.files[0]} has "
              f"{'its row' if st.runs == 1 else 'their rows'}", file=sys.stderr)
        return sweep.status
    if not args.quiet:
        print(f"{args.scene}: {st.runs} runs ({st.ok} ok, {st.blew_up} blew up, {st.error} errors) with "
              f"{st.simulations} Simulation{'s' * (st.simulations != 1)} built, {st.compiles} kernel compilations, "
              f"{st.wall_s:.1f} s")
        for path in sweep.files:
            print(f"wrote {path}")
    return 0
