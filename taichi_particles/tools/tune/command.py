"""`taichi-particles tune`: the command's options and its report (search.tune does the work)."""
from __future__ import annotations

import sys

from ..sweep.command import metric_names, unreachable

TUNE_HELP = "search a scene's parameters for goals on its metrics (Optuna TPE): trials.csv, best.toml, plots"


def add_parser(sub, whole_number, add_common, max_steps: int, i32_max: int):
    """The `tune` subcommand (cli.py calls this)."""
    from ..sweep.command import tile_size
    from ..sweep.metrics import known

    tune = sub.add_parser("tune", help=TUNE_HELP)
    tune.add_argument("scene")
    tune.add_argument("--param", action="append", metavar="PATH=LO:HI[:int][:log]",
                      help="a tuned key and its range, e.g. emitters.0.speed=1:20, simulation.substeps=2:12:int, "
                           "cloth.0.stretch.ks=100:5000:log (repeat for more keys)")
    tune.add_argument("--goal", action="append", metavar="METRIC=TARGET[@W]",
                      help=f"a metric and its target, e.g. peak_height=2m (relative error), mean_alive=2000@2 "
                           f"(weight 2), lowest>=-0.15m or cloth_cost<=8000 (limits); metrics: {', '.join(known())}")
    tune.add_argument("--trials", type=int, default=30, metavar="N", help="runs of the scene (default 30)")
    tune.add_argument("--pareto", action="store_true",
                      help="one objective per goal (a Pareto front) instead of their weighted sum")
    tune.add_argument("--seed", type=whole_number(0, 2**32 - 1), help="the sampler's seed (default the scene's)")
    tune.add_argument("--stop-below", type=float, metavar="OBJ",
                      help="stop once a trial's objective is at most OBJ (e.g. 0.005: within 0.5 %%)")
    tune.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="a fixed override, as in run")
    tune.add_argument("--metric", action="append", metavar="NAME", help="also measured and written to trials.csv")
    tune.add_argument("--out", default="tune", metavar="DIR", help="folder for trials.csv, best.toml and the plots")
    tune.add_argument("--steps", type=whole_number(0, max_steps), help="steps per run (default: the scene's)")
    tune.add_argument("--every", type=whole_number(1, i32_max),
                      help="steps between the frames the metrics read (default: one per video frame)")
    tune.add_argument("--sheet", type=whole_number(0, 64), default=4, metavar="K",
                      help="the contact sheet shows the best K trials (default 4; 0: no sheet)")
    tune.add_argument("--tile", type=tile_size, default=(320, 180), metavar="WxH", help="sheet tile size (320x180)")
    where = tune.add_mutually_exclusive_group()
    where.add_argument("--jobs", type=whole_number(1, 1024), default=1, help="run N trials at once on local processes")
    where.add_argument("--ray", metavar="ADDRESS",
                       help='run the trials through Ray Tune ("local": a new local instance; "auto": the local cluster)')
    add_common(tune)
    tune.set_defaults(func=tune_job)
    return tune


def tune_job(args) -> int:
    """Run the search the options describe; print its summary and files. Exit status 0, 2 bad
    input, 130 / 143 interrupted (trials.csv has the trials done)."""
    from .search import describe, tune

    names = metric_names(args)
    try:
        study = tune(args.scene, args.param or [], args.goal or [], args.trials, args.out, jobs=args.jobs,
                     ray_address=args.ray, seed=args.seed, pareto=args.pareto, overrides=args.set, steps=args.steps,
                     every=args.every, metric_names=names, stop_below=args.stop_below, sheet=args.sheet,
                     tile=args.tile, renderer=args.renderer or "software", quiet=args.quiet)
    except ConnectionError as err:
        raise unreachable(args, err) from None
    files = study.user_attrs["files"]
    if study.user_attrs["status"]:
        print(f"{args.scene}: interrupted after {len(study.trials)} trials; {files[0]} has their rows", file=sys.stderr)
        return study.user_attrs["status"]
    if not args.quiet:
        print(f"{args.scene}: {describe(study)}, {study.user_attrs['wall_s']:.1f} s")
        for path in files:
            print(f"wrote {path}")
    return 0
