"""taichi_particles: a particle-system simulator on Taichi.

The public API, from one place:

    from taichi_particles import Scene, Simulation
    scene = Scene.create(dt=1e-3, steps=1000)
    scene.add_particles(position=[[0, 1, 0]]).add_force("gravity")
    trajectory = Simulation(scene).run()

In Jupyter a cell ending in a Simulation shows a still, one ending in a Trajectory a video
(app/notebook.py, registered when the package is imported inside IPython); `show(obj)` does it
explicitly and `plot(traj, "energy")` returns a matplotlib Figure.

Importing the package never calls `ti.init`; call `taichi_particles.init()`
(or let `Simulation` do it on first use).
"""
import os
import sys

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")  # before taichi is imported: no banner (runtime.init prints it with --verbose)
_QUIET_IMPORT = "IPython" in sys.modules and "taichi" not in sys.modules and "TI_LOG_LEVEL" not in os.environ
if _QUIET_IMPORT:  # in Jupyter, taichi's import logs "Graphical python shell detected" (level info)
    os.environ["TI_LOG_LEVEL"] = "warn"

from .engine import (BatchedSimulation, Collider, Integrator, Model, NaryForce, ParamsModel, Part, Simulation,
                     StagedIntegrator, UnaryForce, build, register_collider, register_force, register_integrator)
from .errors import InputError, ParameterError, SceneError, SceneWarning, SimulationBlowUp
from .io import Trajectory, load_trajectory, read_trajectory
from .runtime import init
from .scene import Scene, load_scene
from .types import Real, Vec3

if _QUIET_IMPORT:  # gone before ti.init, which would warn that its own log level overrides it
    del os.environ["TI_LOG_LEVEL"]

__all__ = ["init", "Scene", "load_scene", "Simulation", "BatchedSimulation", "Trajectory", "read_trajectory",
           "load_trajectory", "InputError", "SceneError", "ParameterError", "SceneWarning", "SimulationBlowUp",
           "register_force", "register_collider", "register_integrator", "UnaryForce", "NaryForce", "Collider",
           "Integrator", "StagedIntegrator", "ParamsModel", "Real", "Vec3", "Part", "build", "Model", "film", "demo_main", "check_file",
           "show", "plot", "tune"]
__version__ = "0.1.0"

_APP = {"film": ".app.run", "demo_main": ".app.demos", "check_file": ".tools.grader", "show": ".app.notebook",
        "plot": ".app.plot", "tune": ".tools.tune"}
"""names from the upper layers, imported on first use (importing the package stays light)"""


def __getattr__(name: str):
    if name in _APP:
        import importlib

        return getattr(importlib.import_module(_APP[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _register_in_ipython() -> None:
    """Inside a running IPython (Jupyter), show Simulations, Trajectories and plots inline
    (app/notebook.py `register`); IPython is never imported here when it is not loaded already."""
    if "IPython" not in sys.modules:
        return
    shell = sys.modules["IPython"].get_ipython()
    if shell is not None:
        from .app.notebook import register

        register(shell)


_register_in_ipython()
