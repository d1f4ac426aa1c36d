"""taichi_particles: a particle-system simulator on Taichi.

Importing the package never calls `ti.init`; call `taichi_particles.init()`
(or let `Simulation` do it on first use).
"""
from .runtime import init

__all__ = ["init"]
__version__ = "0.1.0"
