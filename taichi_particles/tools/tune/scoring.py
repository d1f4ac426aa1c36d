"""How a trial is sampled and scored: the seeded TPE sampler, and a run's outcome as an Optuna state."""
from __future__ import annotations

from . import goals as goal_parsing
from .problem import Problem

STARTUP_TRIALS = 5
"""random trials before TPE models the good and the bad ones (Optuna's default is 10: fewer
converged sooner on the ball and the fountain, docs/bench/tune.md)"""


def sampler(seed: int, parallel: bool):
    """TPE, seeded; `parallel`: trials running at once are counted as lies (constant liar)."""
    import optuna

    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=STARTUP_TRIALS, constant_liar=parallel,
                                      multivariate=True)


def judge(problem: Problem, result, pareto: bool):
    """(Optuna state, values to tell or None, weighted-sum objective or None, reason) of a RunResult."""
    from optuna.trial import TrialState

    if result.status == "blew_up":
        return TrialState.PRUNED, None, None, result.message
    if result.status != "ok":
        return TrialState.FAIL, None, None, result.message
    try:
        errs = goal_parsing.errors(problem.goals, result.metrics)
    except ValueError as err:
        result.message = str(err)
        return TrialState.FAIL, None, None, str(err)
    total = goal_parsing.weighted_sum(problem.goals, errs)
    return TrialState.COMPLETE, (errs if pareto else total), total, ""
