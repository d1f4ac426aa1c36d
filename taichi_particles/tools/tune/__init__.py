"""`taichi-particles tune SCENE --param PATH=LO:HI --goal METRIC=TARGET --trials N`: Optuna's TPE
search for the values of a scene's parameters that meet goals on the sweep's metrics.

space.py parses --param (Optuna distributions), goals.py --goal (errors and the objective),
problem.py turns a trial into a sweep Task, search.py asks / runs / tells (executors.py: here or
--jobs N processes; on_ray.py: Ray Tune), outputs.py writes trials.csv, best.toml, history.png
and the contact sheet.
"""
from .search import tune

__all__ = ["tune"]
