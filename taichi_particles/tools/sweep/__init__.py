"""Parameter sweeps: `taichi-particles sweep SCENE --grid PATH=V1,V2,...` (runner.run_sweep).

grid.py parses and expands the grid, worker.py runs combinations (reusing a group's
compiled kernels), metrics.py measures runs, manifest.py writes sweep.csv, sheet.py the
contact-sheet video and the plot, compiles.py counts kernel compilations.
"""
from .runner import Sweep, SweepStats, run_sweep

__all__ = ["run_sweep", "Sweep", "SweepStats"]
