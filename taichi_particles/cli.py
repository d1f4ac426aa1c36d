"""Command line: taichi-particles run | bench | demo.

Exit status: 0 success, 2 bad input (one line naming file, key and problem),
3 the numerical watchdog stopped the run (the good frames are still written).
"""
import argparse
import sys
from importlib import resources
from pathlib import Path

from .errors import SceneError, SimulationBlowUp

BAD_INPUT, BLOW_UP = 2, 3


def bundled_scene(name: str) -> Path:
    return Path(str(resources.files("taichi_particles") / "scenes" / f"{name}.toml"))


def bundled_scenes() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("taichi_particles").joinpath("scenes").iterdir()
                  if p.name.endswith(".toml"))


def say(args, message: str) -> None:
    if not getattr(args, "quiet", False):
        print(message, flush=True)


def run_scene(scene_path, overrides, steps, dump, args) -> int:
    from .scene import load_scene
    from .simulation import Simulation

    scene = load_scene(scene_path, overrides)
    sim = Simulation(scene)
    dump = dump or scene.output.trajectory
    try:
        traj = sim.run(steps=steps)
    except SimulationBlowUp as err:
        if dump:
            err.trajectory.save(dump)
            print(f"{scene_path}: wrote {len(err.trajectory)} good frames to {dump}", file=sys.stderr)
        print(f"{scene_path}: {err}", file=sys.stderr)
        return BLOW_UP
    st = sim.stats
    say(args, f"{scene_path}: {st.steps} steps of {sim.model.n} particles ({scene.simulation.integrator}, "
              f"{scene.simulation.precision}): compile {st.compile_s:.2f} s, steps {st.step_s:.2f} s")
    if dump:
        traj.save(dump)
        say(args, f"wrote {len(traj)} frames to {dump}")
    return 0


def cmd_run(args) -> int:
    return run_scene(args.scene, args.set, args.steps, args.dump, args)


def cmd_demo(args) -> int:
    if args.name not in bundled_scenes():
        raise SceneError((), f"unknown demo {args.name!r} (choose from: {', '.join(bundled_scenes())})")
    out = Path(args.out or f"out/{args.name}.npz")
    return run_scene(bundled_scene(args.name), args.set, None, str(out), args)


def cmd_bench(args) -> int:
    from .bench import run_benchmark

    return run_benchmark(args.what, args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="taichi-particles", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="simulate a scene file (TOML or JSON)")
    run.add_argument("scene")
    run.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                     help="override a scene key, e.g. simulation.dt=5e-4 or forces.1.kd=0.3")
    run.add_argument("--dump", metavar="TRAJ.npz", help="write the trajectory here")
    run.add_argument("--steps", type=int, help="number of steps (overrides the scene)")
    run.add_argument("--quiet", action="store_true")
    run.set_defaults(func=cmd_run)

    demo = sub.add_parser("demo", help="run a bundled scene")
    demo.add_argument("name", nargs="?", default="bouncing_balls")
    demo.add_argument("--out", help="output path (default out/NAME.npz)")
    demo.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    demo.add_argument("--quiet", action="store_true")
    demo.set_defaults(func=cmd_demo)

    bench = sub.add_parser("bench", help="benchmarks (results as Markdown tables)")
    bench.add_argument("what", choices=["core"])
    bench.add_argument("--particles", type=int, default=1_000_000)
    bench.add_argument("--steps", type=int, default=50)
    bench.add_argument("--repeats", type=int, default=7)
    bench.add_argument("--out", default="bench_results", help="folder for the result files")
    bench.set_defaults(func=cmd_bench)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except SceneError as err:
        print(f"error: {err}", file=sys.stderr)
        return BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
