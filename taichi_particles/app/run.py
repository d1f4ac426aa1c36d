"""`taichi-particles run SCENE`, and `film(scene, ...)`, the same for Python: simulate a scene
into the trajectory, video and frames asked for.

    status = film(scene, "out/cloth.mp4")            # 0 on success, as the command's exit status
    film(scene, "out/flag.mp4", each_frame=gusts)    # gusts(sim) tunes parameters between frames

Bad input prints one line, `error: ...`, exit status 2; a watchdog stop is 3, an output
fault 4, an interruption 130 (Ctrl-C) or 143 (SIGTERM), each with the frames written so far
kept (errors.py names them).
"""
import sys
import time
import warnings

from ..engine.plan import RunPlan, execute
from ..errors import (BAD_INPUT, BLOW_UP, OUTPUT_FAULT, InputError, OptionError, SceneError, SimulationBlowUp,
                      one_line_warnings)


def say(quiet: bool, message: str) -> None:
    if not quiet:
        print(message, flush=True)


def open_movie(look, outs, renderer_kind, quiet, where: str):
    """A Movie for the requested outputs, or None; bad paths and unavailable
    renderers become OptionErrors (exit status 2) before anything is simulated."""
    from ..render.movie import Movie

    if not outs:
        return None
    try:
        movie = Movie(look, outs, renderer_kind, where)
    except (ValueError, RuntimeError) as err:
        raise OptionError((), str(err), file=where) from None
    from ..runtime import verbose

    say(quiet, f"renderer: {movie.renderer_name}{auto_reason(renderer_kind) if verbose() else ''}, "
               f"{look.spec.width}x{look.spec.height} at {look.spec.fps:g} fps")
    return movie


def auto_reason(kind: str) -> str:
    """Why `auto` chose what it chose, for the user."""
    if kind != "auto":
        return ""
    from ..render import probe_info

    info = probe_info()
    if not info["ok"]:
        return f" (auto: GGUI unavailable: {info['reason']})"
    if info["software_vulkan"]:
        return f" (auto: Vulkan here is {info['device']}, a CPU emulation on which GGUI is ~10x slower)"
    return f" (auto: Vulkan device {info['device']})"


def check_outputs(where: str, outputs: dict) -> None:
    """Every output path is checked before anything is simulated (an InputError, exit 2).
    outputs: kind ("trajectory", "video", "frames") -> (path or None, key that asked for it)."""
    from pathlib import Path

    from ..io import check_output

    seen = {}
    for kind, (path, key) in outputs.items():
        if not path:
            continue
        same = seen.get(Path(path).resolve())
        if same is not None:
            raise OptionError(key, f"{path} is also the {same[0]} output ({'.'.join(map(str, same[1]))}): "
                                  "give each output its own path", file=where)
        seen[Path(path).resolve()] = (kind, key)
    for kind, (path, key) in outputs.items():
        if path:
            check_output(path, kind, where, key)


def asked(option, scene_value, option_name: str, key: tuple):
    """The output an option or the scene's [output] key asks for, with the name of who asked."""
    return (option, (option_name,)) if option else (scene_value, key)


def camera_option(text: str | None):
    """--camera: "follow", "orbit" or an inline TOML table such as
    '{ position = [0, 2, 8], lookat = [0, 1, 0] }' (the keys of [render] camera); None: not given."""
    import tomllib

    from ..scene.schema import CameraSpec, validated

    if text is None or text.strip() in ("follow", "orbit"):
        return None if text is None else text.strip()
    try:
        table = tomllib.loads("camera = " + text)["camera"]
    except tomllib.TOMLDecodeError as err:
        raise OptionError(("--camera",), f"is not \"follow\", \"orbit\" or an inline TOML table ({err})") from None
    if not isinstance(table, dict):
        raise OptionError(("--camera",), "is not \"follow\", \"orbit\" or an inline TOML table")
    try:
        return validated(CameraSpec, table)
    except SceneError as err:
        raise OptionError(("--camera",) + err.path, err.message) from None


def with_camera(spec, camera):
    """The RenderSpec `spec` with its camera replaced by a camera_option (None: unchanged)."""
    return spec if camera is None else spec.model_copy(update={"camera": camera})


def run_scene(scene_path, overrides=(), steps=None, dump=None, out=None, frames=None, renderer=None,
              quiet=False, camera=None) -> int:
    """Simulate a scene file; write the trajectory, video and frames asked for (see run_loaded);
    `camera`: the --camera text, replacing [render] camera."""
    from ..scene import load_scene

    cam = camera_option(camera)
    scene = load_scene(scene_path, overrides)
    if cam is not None:
        scene.render = with_camera(scene.render, cam)
    if dump or out or frames:  # the command line names its outputs: only those are written, not [output]'s too
        unasked = {k: (getattr(scene.output, k), option) for k, option in
                   (("trajectory", "--dump"), ("video", "--out"), ("frames", "--frames")) if getattr(scene.output, k)}
        if unasked:
            say(quiet, f"{scene_path}: writing only the outputs the command line names, not " + ", ".join(
                f"[output] {k} = {path} ({option} {path} writes it too)" for k, (path, option) in unasked.items()))
            scene.output = scene.output.model_copy(update=dict.fromkeys(unasked))
    return run_loaded(scene, str(scene_path), steps, dump, out, frames, renderer, quiet)


def run_loaded(scene, where: str, steps=None, dump=None, out=None, frames=None, renderer=None, quiet=False,
               each_frame=None) -> int:
    """Simulate a validated Scene; write the trajectory, video and frames asked for (the
    options, else the scene's [output] keys). Returns the exit status.

    Outputs are checked first, written while the run goes, and closed with every
    frame so far on a watchdog stop or an interruption (Ctrl-C, SIGTERM). Without
    `each_frame` nothing can tune the run, so every parameter is compiled in; with it,
    `each_frame(sim)` is called after every movie frame, before the next frame's steps
    (to change tunables during the run: `sim.set_param("forces.1.velocity", ...)`)."""
    from ..engine.simulation import Simulation
    from ..engine.stability import warning_line
    from ..render.look import look_for_simulation

    outputs = {"trajectory": asked(dump, scene.output.trajectory, "--dump", ("output", "trajectory")),
               "video": asked(out, scene.output.video, "--out", ("output", "video")),
               "frames": asked(frames, scene.output.frames, "--frames", ("output", "frames"))}
    check_outputs(where, outputs)
    dump, video, frames = (outputs[k][0] for k in ("trajectory", "video", "frames"))
    sim = Simulation(scene, tunable=each_frame is not None)
    warning = warning_line(sim, where)
    if warning:
        print(warning, file=sys.stderr)
    steps = scene.simulation.step_count() if steps is None else steps
    outs = [p for p in (video, frames) if p]
    movie = open_movie(look_for_simulation(sim), outs, renderer or scene.render.renderer, quiet, where) if outs else None
    plan = RunPlan(steps, record_every=sim.scene.record_every() if dump else 0,
                   return_each_frame=each_frame is not None, **movie_cadence(scene.render, sim.dt, movie))
    if dump:
        line, warning = recording_lines(sim, plan, dump, where)
        say(quiet, line)
        if warning:
            print(warning, file=sys.stderr)
    return simulate(sim, plan, where, dump, movie, outs, quiet, each_frame)


LARGE_TRAJECTORY = 2**30
"""bytes of a trajectory file above which `run` warns before it starts (1 GiB)"""


def recording_lines(sim, plan, dump, where: str) -> tuple[str, str | None]:
    """Before the run: how many frames the trajectory takes and about how large it will be; and a
    warning when that is above LARGE_TRAJECTORY (None otherwise)."""
    every, steps = plan.record_every, plan.steps
    frames = steps // every + 1 + (1 if steps % every else 0)  # every multiple of every, the first and the last
    unwrapped = 3 * (8 if sim.scene.simulation.precision == "f64" else 4) * sim.state.n  # stored like x
    size = frames * (sim.state.frame_bytes() + (unwrapped if sim.scene.output.unwrapped else 0) + 8)  # + t
    fps = sim.scene.render.fps
    why = "" if sim.scene.output.every is not None else f", one per video frame at [render] fps = {fps:g}"
    compressed = " before compression" if str(dump).endswith(".npz") else ""
    line = (f"{where}: recording {frames:,} frame{'s' if frames != 1 else ''} to {dump} (every {every:,} "
            f"step{'s' if every != 1 else ''}{why}): about {size_words(size)}{compressed}")
    warning = None
    if size > LARGE_TRAJECTORY:
        warning = (f"warning: {where}: the trajectory {dump} will take about {size_words(size)}{compressed} "
                   f"({frames:,} frames of {sim.state.n:,} particles): record fewer frames with [output] every "
                   f"(--set output.every=K, K > {every:,})")
    return line, warning


def size_words(size: float) -> str:
    """'12 MB', '3.4 GB' (powers of 1000)."""
    return f"{size / 1e9:.1f} GB" if size >= 1e9 else f"{size / 1e6:.3g} MB" if size >= 1e5 else f"{size / 1e3:.3g} kB"


def movie_cadence(spec, dt: float, movie) -> dict:
    """RunPlan keys for the movie: frame k at t = k / fps, the step nearest to it (movie_period,
    1 / (fps dt) steps, when that is not a whole number), or every [render] steps_per_frame;
    sets movie.speed = simulated seconds per second of video."""
    if movie is None:
        return {}
    period = 1.0 / (spec.fps * dt)
    if spec.steps_per_frame is None and abs(period - round(period)) > 1e-6 * period and period > 1:
        movie.speed = 1.0
        return {"movie_period": period}
    from ..render.movie import steps_per_frame

    every = steps_per_frame(spec, dt)
    movie.speed = every * dt * spec.fps
    return {"movie_every": every}


def simulate(sim, plan, where: str, dump, movie, outs: list, quiet: bool, each_frame=None) -> int:
    """Run the plan into the outputs; report what was written and how the run ended."""
    from ..io import Interrupted, OutputError, interruptible, open_writer
    from .progress import RunProgress

    progress = RunProgress(plan.steps, quiet)
    writer, status, ending = None, 0, None
    t0 = time.perf_counter()
    try:
        with interruptible():
            writer = open_writer(dump, sim.header_static()) if dump else None

            def on_frame(step, frame, record, film):
                if record and writer is not None:
                    writer.add(sim.time_at(step), sim.file_frame(frame))
                if film and movie is not None:
                    movie.add(frame, t=sim.time_at(step))
                if film and each_frame is not None:
                    each_frame(sim)

            execute(sim, plan, on_frame=on_frame,
                    on_progress=lambda done: progress.update(done, movie.frames if movie else 0))
    except SimulationBlowUp as err:
        status, ending = BLOW_UP, f"{where}: {err}"
    except Interrupted as err:
        status, ending = err.status, f"{where}: interrupted by {err.signal_name} at step {sim.step_count}"
    except OutputError as err:
        status, ending = OUTPUT_FAULT, f"error: {err}"
    finally:
        progress.close()
    wrote, errors = close_outputs(writer, movie, dump, outs)
    if ending:
        print(ending, file=sys.stderr)
    status = report(wrote, errors, quiet, status)
    if not status:
        say(quiet, summary(sim, movie, time.perf_counter() - t0, where))
    return status


def close_outputs(writer, movie, dump, outs: list) -> tuple[list[str], list[str]]:
    """Close the trajectory and the movie, each on its own (one failing keeps the other).
    Returns (what was written, errors): one line per output."""
    from ..io import OutputError
    from ..render.movie import video_words

    wrote, errors = [], []
    for what, count, path, close, discard in (
            ("trajectory", writer.frames if writer else 0, dump, writer and writer.close, writer and writer.abort),
            ("movie", movie.frames if movie else 0, ", ".join(outs), movie and movie.close, movie and movie.abort)):
        if not close:
            continue
        try:
            if count:
                close()
                length = f": {video_words(count, movie.look.spec.fps, movie.speed)}" if what == "movie" else ""
                wrote.append(f"wrote {count} frame{'s' if count != 1 else ''} to {path}{length}")
            else:
                discard()
                wrote.append(f"no frames were recorded: {path} was not written")
        except OutputError as err:
            errors.append(f"error: {err}")
    return wrote, errors


def report(wrote: list[str], errors: list[str], quiet: bool, status: int, suffix: str = "") -> int:
    """Print what close_outputs found (errors on stderr, always); the exit status it leaves."""
    for line in errors:
        print(line, file=sys.stderr)
    for line in wrote:
        say(quiet and not status, line + (suffix if not status and line.startswith("wrote") else ""))
    return status or (OUTPUT_FAULT if errors else 0)


def summary(sim, movie, wall: float, where: str) -> str:
    st, spec = sim.stats, sim.scene.simulation
    share = ""
    if movie:
        share = (f", render {movie.render_s:.2f} s ({100 * movie.render_s / max(wall, 1e-9):.0f}% of the run)"
                 f", encode {movie.write_s:.2f} s")
    method = sim.integrator.summary()  # implicit Euler: its CG iterations, formulation and preconditioner
    share += f", {method}" if method else ""
    pools = "".join(f"\n{where}: {line}" for line in sim.emitter_report())
    pools += "".join(f"\n{where}: {part.summary()}" for part in sim.parts.every if part.summary())  # born, dropped, alive per emitter
    return (f"{where}: {st.steps} steps of {sim.state.n} particles ({spec.integrator}, {spec.precision}): "
            f"compile {st.compile_s:.2f} s, steps {st.step_s:.2f} s{share}{pools}")


def film(scene, out=None, *, frames=None, dump=None, steps=None, each_frame=None, renderer=None,
         quiet=False, where: str | None = None) -> int:
    """Simulate `scene` (a Scene) and write a video `out` (.mp4 / .gif), PNG `frames` (a
    folder) and a trajectory `dump` (.npz / .h5), at the scene's [render] fps. `steps`
    overrides the scene's; `each_frame(sim)` runs after each movie frame (the run is then
    tunable, else every parameter is compiled in). `where` names the run in messages
    (default: the script's name). Returns the exit status."""

    where = where or (sys.argv[0] or "film")
    out, frames, dump = (None if path is None else str(path) for path in (out, frames, dump))
    with warnings.catch_warnings():
        warnings.showwarning = one_line_warnings(where, warnings.showwarning)
        try:
            return run_loaded(scene, where, steps, dump, out, frames, renderer, quiet, each_frame)
        except InputError as err:
            if not err.file:
                err.file = where
            print(f"error: {err}", file=sys.stderr)
            return BAD_INPUT
