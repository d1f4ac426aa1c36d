"""`--ray ADDRESS`: the same search through Ray Tune (a Tuner with OptunaSearch and the same
seeded TPE sampler), each trial a Ray Tune trial on the cluster running the sweep Task.

A finished trial reports its status, reason, metrics and the goals' errors; one without an
"objective" (pruned: the watchdog stopped it) is told to Optuna as pruned by OptunaSearch
itself. A callback in this process writes each trial's row as it finishes and adds the trial
to the Study that `tune` returns (optuna's create_trial), so the outputs are those of a local tune.
"""
from __future__ import annotations

import os
import shutil
import tempfile

from ray.tune.stopper import Stopper


def key(k: int) -> str:
    """Ray Tune's name of the k-th param (paths hold dots, which Ray's result tables split on)."""
    return f"p{k}"


def trainable(config: dict, problem=None, pareto: bool = False) -> None:
    """One trial, in a Ray worker: run the Task and report what tune's judge makes of it."""
    from ray import tune as ray_tune

    from ..sweep.worker import run_task
    from .scoring import judge

    values = {p.path: p.value(config[key(k)]) for k, p in enumerate(problem.params)}
    done = run_task(problem.task(0, values))
    result = done.runs[0]
    state, told, objective, reason = judge(problem, result, pareto)
    report = {"status": result.status, "reason": reason, "wall_s": result.wall_s, "backend": done.backend,
              **{f"metric:{name}": float(v) for name, v in result.metrics.items()}}
    if objective is not None:
        report["objective"] = objective
        if pareto:
            report.update({f"goal{g}": e for g, e in enumerate(told)})
    ray_tune.report(report)


def search_on_ray(problem, study, trials: int, pareto: bool, record, stop_below) -> None:
    """Run `trials` trials on the connected Ray cluster (ray.init already done)."""
    from optuna.trial import TrialState, create_trial
    from ray import tune as ray_tune
    from ray.tune.search.optuna import OptunaSearch

    from ..sweep.worker import RunResult
    from .scoring import sampler

    names = [f"goal{g}" for g in range(len(problem.goals))] if pareto else "objective"
    searcher = OptunaSearch(space={key(k): p.distribution() for k, p in enumerate(problem.params)},
                            metric=names, mode=["min"] * len(names) if pareto else "min",
                            sampler=sampler(problem.seed, True))
    distributions = {p.path: p.distribution() for p in problem.params}

    class Record(ray_tune.Callback):
        """Each finished Ray trial: a row of trials.csv and a trial of the returned Study."""

        def on_trial_complete(self, iteration, trials, trial, **info):
            self.add(trial, trial.last_result or {})

        def on_trial_error(self, iteration, trials, trial, **info):
            self.add(trial, {"status": "error", "reason": "the Ray trial failed"})

        def add(self, trial, report):
            values = {p.path: p.value(trial.config[key(k)]) for k, p in enumerate(problem.params)}
            status = report.get("status", "error")
            result = RunResult(len(study.trials), status,
                               {n[len("metric:"):]: v for n, v in report.items() if n.startswith("metric:")},
                               report.get("wall_s", 0.0), None, report.get("reason", ""))
            objective = report.get("objective")
            state = {"ok": TrialState.COMPLETE, "blew_up": TrialState.PRUNED}.get(status, TrialState.FAIL)
            if objective is None and state == TrialState.COMPLETE:
                state = TrialState.FAIL
            told = {}
            if state == TrialState.COMPLETE:
                told = {"values": [report[n] for n in names]} if pareto else {"value": objective}
            study.add_trial(create_trial(params={p: values[p] for p in distributions}, distributions=distributions,
                                         state=state, user_attrs={"status": status, "reason": result.message,
                                                                  "metrics": result.metrics}, **told))
            record(result.index, values, report.get("backend", ""), result, objective)

    storage = tempfile.mkdtemp(prefix="taichi-particles-tune-")
    quiet = os.environ.get("RAY_AIR_NEW_OUTPUT")
    os.environ["RAY_AIR_NEW_OUTPUT"] = "0"  # Ray Tune's older reporter, which verbose=0 silences (the newer prints tables)
    try:
        tuner = ray_tune.Tuner(
            ray_tune.with_parameters(trainable, problem=problem, pareto=pareto),
            tune_config=ray_tune.TuneConfig(search_alg=searcher, num_samples=trials, reuse_actors=True),
            run_config=ray_tune.RunConfig(storage_path=storage, name="tune", verbose=0, callbacks=[Record()],
                                          stop=None if stop_below is None else Enough(stop_below)))
        tuner.fit()
    finally:
        shutil.rmtree(storage, ignore_errors=True)
        if quiet is None:
            os.environ.pop("RAY_AIR_NEW_OUTPUT", None)
        else:
            os.environ["RAY_AIR_NEW_OUTPUT"] = quiet


class Enough(Stopper):
    """Ray Tune stopper: end the whole search once a trial's objective is at most `limit`."""

    def __init__(self, limit: float):
        self.limit, self.met = limit, False

    def __call__(self, trial_id, result) -> bool:
        objective = result.get("objective")
        self.met = self.met or (objective is not None and objective <= self.limit)
        return False

    def stop_all(self) -> bool:
        return self.met
