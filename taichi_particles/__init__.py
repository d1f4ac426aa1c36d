"""taichi_particles: a particle-system simulator on Taichi.

The public API, from one place:

    from taichi_particles import Scene, Simulation
    scene = Scene.create(dt=1e-3, steps=1000)
    scene.add_particles(position=[[0, 1, 0]]).add_force("gravity")
    trajectory = Simulation(scene).run()

Importing the package never calls `ti.init`; call `taichi_particles.init()`
(or let `Simulation` do it on first use).
"""
import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")  # before taichi is imported: no banner (runtime.init prints it with --verbose)

from .engine import (BatchedSimulation, Collider, Integrator, Model, NaryForce, ParamsModel, Part, Simulation,
                     StagedIntegrator, UnaryForce, build, register_collider, register_force, register_integrator)
from .errors import InputError, ParameterError, SceneError, SceneWarning, SimulationBlowUp
from .io import Trajectory, load_trajectory, read_trajectory
from .runtime import init
from .scene import Scene, load_scene
from .types import Real, Vec3

__all__ = ["init", "Scene", "load_scene", "Simulation", "BatchedSimulation", "Trajectory", "read_trajectory",
           "load_trajectory", "InputError", "SceneError", "ParameterError", "SceneWarning", "SimulationBlowUp",
           "register_force", "register_collider", "register_integrator", "UnaryForce", "NaryForce", "Collider",
           "Integrator", "StagedIntegrator", "ParamsModel", "Real", "Vec3", "Part", "build", "Model", "film", "demo_main", "check_file"]
__version__ = "0.1.0"

_APP = {"film": ".app.run", "demo_main": ".app.demos", "check_file": ".tools.grader"}
"""names from the upper layers, imported on first use (importing the package stays light)"""


def __getattr__(name: str):
    if name in _APP:
        import importlib

        return getattr(importlib.import_module(_APP[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
