"""`tune(scene, params, goals, trials)`: Optuna's TPE search over a scene's parameters.

Each trial is one run of the scene with the trial's values (a sweep Task: tunable paths are
`set_param` on one compiled Simulation, structural ones rebuild it), measured by the sweep's
metrics and scored by the goals (goals.py). A run the watchdog stops is a *pruned* trial (its
reason in trials.csv); one that fails otherwise, or measures nothing, a *failed* one. The
sampler is seeded (`seed`, default the scene's simulation.seed), so a serial tune is the same
every time; with jobs > 1 trials run while others are asked (TPE's constant liar) and the
order of finishing decides what is asked next.
"""
from __future__ import annotations

import math
import sys
import tempfile
import time
import uuid
from pathlib import Path

from ...errors import OptionError
from ..sweep import grid, metrics
from . import goals as goal_parsing
from . import outputs, space
from .problem import Problem, axes, ends
from .scoring import judge, sampler

SHEET_TRIALS = 4
"""the best trials the contact sheet shows"""


def scene_file(scene, folder: Path) -> tuple[str, str]:
    """(path of a scene file, name for messages): a path is used as it is; a Scene is written to
    `folder`/scene.toml."""
    from ...scene.schema import Scene

    if not isinstance(scene, Scene):
        return str(scene), str(scene)
    import tomli_w

    path = folder / "scene.toml"
    path.write_text(tomli_w.dumps(scene.model_dump(exclude_none=True, mode="json")))
    return str(path), "scene"


def make_problem(scene, params, goals, overrides, metric_names, steps, every, seed, folder: Path):
    """Parse and validate everything (an InputError naming the option when bad) before any trial."""
    from ...errors import SceneError
    from ...scene.loader import apply_override, read_raw, resolve_file_paths

    params = space.parse_space(list(params))
    goals = goal_parsing.parse_goals(list(goals))
    names = list(dict.fromkeys([g.metric for g in goals] + metrics.check_names(list(metric_names or []))))
    path, name = scene_file(scene, folder)
    base = grid.validate(path, ends(params)[:1], overrides, option="--param")  # the file and LO ends
    grid.validate(path, ends(params)[1:], overrides, option="--param")  # HI ends
    raw = read_raw(path)
    try:
        for assignment in overrides:
            apply_override(raw, assignment)
    except SceneError as err:
        err.file = name
        raise
    resolve_file_paths(raw, Path(path).resolve().parent)
    scene0 = base[0]
    problem = Problem(name, raw, params, goals, names, steps=steps, every=every, arch=scene0.simulation.arch,
                      seed=scene0.simulation.seed if seed is None else seed, tune_id=uuid.uuid4().hex)
    return problem, path


def tune(scene, params, goals, trials: int, out="tune", *, jobs: int = 1, ray_address: str | None = None,
         seed: int | None = None, pareto: bool = False, overrides=(), steps: int | None = None,
         every: int | None = None, metric_names=None, stop_below: float | None = None,
         sheet: int = SHEET_TRIALS, tile=(320, 180), renderer: str = "software", quiet: bool = True):
    """Search `params` (`["PATH=LO:HI[:int][:log]", ...]`) of `scene` (a file or a Scene) for `goals`
    (`["METRIC=TARGET", ...]`) in `trials` runs; write trials.csv, best.toml, history.png and sheet.mp4
    (the best `sheet` trials; 0 or tile=None: none) into `out`. Returns the optuna Study; its
    user_attrs hold "files" (written), "status" (0, or 130 / 143 when interrupted: trials.csv
    has the trials done) and, run here or on --jobs, "simulations" (built: 1 per process when
    only tunables are tuned). `stop_below`: stop asking once a trial's objective is at most this."""
    import optuna

    from ... import runtime
    from ...io import Interrupted, interruptible
    from ...io.paths import writable_folder
    from ..sweep.runner import package_version, ray_cpus, tunable_paths

    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise OptionError(("--trials",), f"must be a whole number of at least 1, got {trials!r}")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with tempfile.TemporaryDirectory() as folder:
        problem, path = make_problem(scene, params, goals, overrides, metric_names, steps, every, seed, Path(folder))
    out = Path(out)
    writable_folder(out, "tune", problem.scene_name)  # after the input is known good, before any trial
    runtime.init(problem.arch)
    if ray_address:
        ray_cpus(ray_address)
    problem.tunable, probe = tunable_paths(load(problem), axes(problem.params))
    if ray_address or len(problem.tunable) != len(problem.params):
        probe = None  # it runs the trials only when they all share its values (and run here)
    directions = ["minimize"] * (len(problem.goals) if pareto else 1)
    study = optuna.create_study(directions=directions, sampler=sampler(problem.seed, jobs > 1 or bool(ray_address)))
    header = outputs.columns(problem.params, problem.metrics, pareto)
    rows, version, status, t0 = {}, package_version(), 0, time.perf_counter()
    trials_csv = out / "trials.csv"

    def record(number, values, backend, result, objective):
        rows[number] = outputs.row(problem, number, values, backend, result, objective, version)
        if pareto:
            front = {t.number for t in study.best_trials}
            for n, r in rows.items():
                r["pareto"] = "1" if n in front else "0"
        outputs.manifest.write(trials_csv, header, rows)
        if result.status != "ok" and not quiet:
            print(f"{problem.scene_name}: trial {number} ({problem.combination(number, values).label()}): "
                  f"{result.status}: {result.message.splitlines()[0] if result.message else ''}", file=sys.stderr)

    try:
        with interruptible():
            if ray_address:
                from .on_ray import search_on_ray

                search_on_ray(problem, study, trials, pareto, record, stop_below)
            else:
                search_here(problem, study, trials, jobs, probe, pareto, record, stop_below)
            files = [trials_csv, *finish(problem, study, out, pareto, sheet, tile, renderer)]
    except Interrupted as err:
        status, files = err.status, [trials_csv]
        outputs.manifest.write(trials_csv, header, rows)
    study.set_user_attr("files", [str(f) for f in files])
    study.set_user_attr("status", status)
    study.set_user_attr("wall_s", time.perf_counter() - t0)
    return study


def load(problem: Problem):
    """The validated base Scene of the problem's table."""
    from ...scene.schema import Scene, validated

    return validated(Scene, problem.raw)


def search_here(problem, study, trials, jobs, probe, pareto, record, stop_below):
    """Ask, run, tell: `jobs` trials in flight (in this process when 1), `trials` in all."""
    from .executors import Here, Processes

    runner = Processes(jobs) if jobs > 1 else Here(problem.tune_id, probe)
    distributions = {p.path: p.distribution() for p in problem.params}
    running, asked, stop = {}, 0, False
    try:
        while running or (asked < trials and not stop):
            while asked < trials and not stop and len(running) < max(1, jobs):
                trial = study.ask(distributions)
                values = {p.path: p.value(trial.params[p.path]) for p in problem.params}
                runner.submit(trial.number, problem.task(trial.number, values))
                running[trial.number] = (trial, values)
                asked += 1
            number, done = runner.done()
            study.set_user_attr("simulations", study.user_attrs.get("simulations", 0) + done.simulations)
            trial, values = running.pop(number)
            result = done.runs[0]
            state, told, objective, reason = judge(problem, result, pareto)
            for key, value in (("status", result.status), ("reason", reason), ("metrics", result.metrics),
                               ("backend", done.backend)):
                trial.set_user_attr(key, value)
            study.tell(trial, told, state=state)
            record(number, values, done.backend, result, objective)
            stop = stop or (objective is not None and stop_below is not None and objective <= stop_below)
    finally:
        runner.close()


def best_trials(study, problem, pareto: bool, count: int) -> list:
    """The `count` finished trials with the smallest weighted sum, best first (on a Pareto
    front: its members first)."""
    from optuna.trial import TrialState

    done = [t for t in study.trials if t.state == TrialState.COMPLETE]
    front = {t.number for t in study.best_trials} if pareto and done else set()

    def score(t):
        values = t.values if pareto else [t.value]
        total = goal_parsing.weighted_sum(problem.goals, values) if pareto else values[0]
        return (t.number not in front, total, t.number)

    return sorted(done, key=score)[:count]


def finish(problem, study, out: Path, pareto: bool, sheet: int, tile, renderer: str) -> list:
    """best.toml, history.png (pareto.png) and sheet.mp4, from the finished study."""
    best = best_trials(study, problem, pareto, max(1, sheet))
    if not best:
        return []
    values = [(t.number, {p.path: p.value(t.params[p.path]) for p in problem.params}) for t in best]
    files = [outputs.write_best(out / "best.toml", problem.scene_table(values[0][1]))]
    study.set_user_attr("best_trial", best[0].number)
    if pareto:
        target = lambda t: goal_parsing.weighted_sum(problem.goals, t.values)  # noqa: E731
        files.append(outputs.write_history(out / "history.png", study, target, "weighted sum of the goals' errors"))
        files.append(outputs.write_front(out / "pareto.png", study, [g.text() for g in problem.goals]))
    else:
        files.append(outputs.write_history(out / "history.png", study))
    if sheet and tile is not None:
        written = outputs.write_sheet(out / "sheet.mp4", problem, values[:sheet], tile, renderer,
                                      load(problem).render.fps)
        files += [written] if written else []
    return files


def describe(study) -> str:
    """One line: trials (completed, pruned, failed) and the best objective."""
    from optuna.trial import TrialState

    states = [t.state for t in study.trials]
    n = {s: states.count(s) for s in (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL)}
    best = study.user_attrs.get("best_trial")
    text = (f"{len(states)} trials ({n[TrialState.COMPLETE]} ok, {n[TrialState.PRUNED]} pruned (blew up), "
            f"{n[TrialState.FAIL]} failed)")
    if best is not None:
        trial = study.trials[best]
        score = trial.value if len(study.directions) == 1 else None
        text += f"; best: trial {best}" + (f", objective {score:.3g}" if score is not None and math.isfinite(score) else "")
    return text
