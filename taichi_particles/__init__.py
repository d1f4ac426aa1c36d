"""taichi_particles: a particle-system simulator on Taichi.

Importing the package never calls `ti.init`; call `taichi_particles.init()`
(or let `Simulation` do it on first use).
"""
import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")  # before taichi is imported: no banner (runtime.init prints it with --verbose)

from .errors import SceneError, SimulationBlowUp
from .film import film
from .forces import ParamsModel, UnaryForce, register_force
from .integrators import register_integrator
from .runtime import init
from .scene import Scene, load_scene
from .simulation import Simulation

__all__ = ["init", "Scene", "load_scene", "Simulation", "SceneError", "SimulationBlowUp",
           "register_force", "register_integrator", "UnaryForce", "ParamsModel", "film"]
__version__ = "0.1.0"
