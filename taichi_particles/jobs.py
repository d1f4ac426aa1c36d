"""What the `run`, `demo` and `render` commands do, apart from argument parsing."""
import math
import sys
import time

import numpy as np

from .errors import SceneError, SimulationBlowUp

BLOW_UP = 3


def say(quiet: bool, message: str) -> None:
    if not quiet:
        print(message, flush=True)


def open_movie(look, outs, renderer_kind, quiet, where: str):
    """A Movie for the requested outputs, or None; bad paths and unavailable
    renderers become SceneErrors (exit status 2) before anything is simulated."""
    from .movie import Movie

    if not outs:
        return None
    try:
        movie = Movie(look, outs, renderer_kind)
    except (ValueError, RuntimeError) as err:
        raise SceneError((), str(err), file=where) from None
    say(quiet, f"renderer: {movie.renderer_name}{auto_reason(renderer_kind)}, "
               f"{look.spec.width}x{look.spec.height} at {look.spec.fps:g} fps")
    return movie


def show_scene(scene_path, overrides=(), max_frames=None) -> int:
    """Open the scene in an interactive window (see window.py)."""
    from .movie import look_for_simulation, steps_per_frame
    from .scene import load_scene
    from .simulation import Simulation
    from .window import has_display, show

    if not has_display():  # before any work
        raise SceneError((), "--show needs a display (DISPLAY is not set); render headless with --out video.mp4",
                         file=str(scene_path))
    scene = load_scene(scene_path, overrides)
    sim = Simulation(scene)
    frames = show(sim, look_for_simulation(sim), steps_per_frame(scene.render, sim.dt), max_frames)
    print(f"{scene_path}: showed {frames} frames, {sim.step_count} steps")
    return 0


def auto_reason(kind: str) -> str:
    """Why `auto` chose what it chose, for the user."""
    if kind != "auto":
        return ""
    from .render import probe_info

    info = probe_info()
    if not info["ok"]:
        return f" (auto: GGUI unavailable: {info['reason']})"
    if info["software_vulkan"]:
        return f" (auto: Vulkan here is {info['device']}, a CPU emulation on which GGUI is ~10x slower)"
    return f" (auto: Vulkan device {info['device']})"


def check_scene(scene_path, overrides=()) -> int:
    """Print the stable-step report for a scene (`taichi-particles check`)."""
    from .scene import load_scene
    from .simulation import Simulation
    from .stability import check_report

    sim = Simulation(load_scene(scene_path, overrides))
    print(f"{scene_path}: {check_report(sim)}")
    return 0


def stability_warning(sim, where: str) -> str | None:
    """A one-line warning when dt exceeds the stable step estimated for the scene, else None."""
    from .stability import check, substeps_for

    c = check(sim)
    if c["verdict"] == "never_stable":
        return (f"warning: {where}: {c['integrator']} amplifies the fastest spring mode at any dt "
                f"(ω_max ≈ {c['mode']['omega']:.4g} rad/s); use symplectic_euler, verlet or rk4")
    if c["verdict"] == "unstable":
        need = substeps_for(c["dt"], c["limit"])
        return (f"warning: {where}: step {c['h']:.4g} s exceeds the largest stable step ≈ {c['limit']:.4g} s for "
                f"{c['integrator']} (ω_max ≈ {c['mode']['omega']:.4g} rad/s); try substeps = {need} or "
                f"substeps = \"auto\" (taichi-particles check tells more)")
    return None


def run_scene(scene_path, overrides=(), steps=None, dump=None, out=None, frames=None, renderer=None,
              quiet=False) -> int:
    """Simulate a scene file; write the trajectory, video and frames asked for."""
    from .movie import look_for_simulation, steps_per_frame
    from .progress import RunProgress
    from .scene import load_scene
    from .simulation import Simulation

    scene = load_scene(scene_path, overrides)
    sim = Simulation(scene)
    warning = stability_warning(sim, str(scene_path))
    if warning:
        print(warning, file=sys.stderr)
    steps = scene.simulation.step_count() if steps is None else steps
    dump = dump or scene.output.trajectory
    outs = [p for p in (out or scene.output.video, frames or scene.output.frames) if p]
    movie = open_movie(look_for_simulation(sim), outs, renderer or scene.render.renderer, quiet, str(scene_path))
    spf = steps_per_frame(scene.render, sim.dt)
    keep = scene.output.every if dump else 0
    every = math.gcd(spf, keep) if movie and keep else (spf if movie else scene.output.every)
    progress = RunProgress(steps, quiet)
    start = sim.step_count

    def on_frame(step, frame):
        if movie is not None and ((step - start) % spf == 0 or step == start + steps):
            movie.add(frame["x"], frame["alive"])
        progress.update(step - start, movie.frames if movie else 0)

    t0 = time.perf_counter()
    status, blow_up = 0, None
    try:
        traj = sim.run(steps=steps, every=every, on_frame=on_frame, keep_every=keep)
    except SimulationBlowUp as err:
        traj, status, blow_up = err.trajectory, BLOW_UP, err
    finally:
        progress.close()
        if movie is not None:
            movie.close()
    if blow_up is not None:
        print(f"{scene_path}: {blow_up}", file=sys.stderr)
    wall = time.perf_counter() - t0
    if dump:
        traj.save(dump)
        say(quiet and not status, f"wrote {len(traj)} {'good ' if status else ''}frames to {dump}")
    for path in outs:
        say(quiet and not status, f"wrote {movie.frames} {'good ' if status else ''}frames to {path}")
    if not status:
        st = sim.stats
        share = ""
        if movie:
            share = (f", render {movie.render_s:.2f} s ({100 * movie.render_s / max(wall, 1e-9):.0f}% of the run)"
                     f", encode {movie.write_s:.2f} s")
        say(quiet, f"{scene_path}: {st.steps} steps of {sim.model.n} particles ({scene.simulation.integrator}, "
                   f"{scene.simulation.precision}): compile {st.compile_s:.2f} s, steps {st.step_s:.2f} s{share}")
    return status


def render_trajectory(path, out=None, frames=None, renderer=None, quiet=False, **overrides) -> int:
    """Render a dumped trajectory without simulating again."""
    from . import runtime
    from .movie import look_for_trajectory
    from .trajectory import load_trajectory

    try:
        data = load_trajectory(path)
    except FileNotFoundError:
        raise SceneError((), "no such file", file=str(path)) from None
    except (OSError, ValueError) as err:
        raise SceneError((), f"not a trajectory file ({err})", file=str(path)) from None
    missing = [k for k in ("x", "alive", "color", "radius", "springs") if k not in data]
    if missing:
        raise SceneError((), f"not a trajectory file: missing {', '.join(missing)}", file=str(path))
    outs = [p for p in (out, frames) if p]
    if not outs:
        raise SceneError((), "nothing to write: give --out VIDEO and/or --frames DIR", file=str(path))
    try:
        look = look_for_trajectory(data, overrides)
    except ValueError as err:
        raise SceneError((), str(err).splitlines()[0], file=str(path)) from None
    runtime.init("cpu")
    movie = open_movie(look, outs, renderer or look.spec.renderer, quiet, str(path))
    t0 = time.perf_counter()
    with movie:
        for x, alive in zip(data["x"], data["alive"]):
            movie.add(np.asarray(x), np.asarray(alive, bool))
    for p in outs:
        say(quiet, f"wrote {movie.frames} frames to {p} in {time.perf_counter() - t0:.2f} s")
    return 0
