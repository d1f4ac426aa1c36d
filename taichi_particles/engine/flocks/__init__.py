"""Flocks and crowds: boids steered by Reynolds' rules on the shared neighbour grid (boids.py).
A new rule is a term of `Flock.steering` with its desired velocity, as the others."""
from . import boids  # noqa: F401  (registers the flock part)
from .boids import Flock, order_parameter

__all__ = ["Flock", "order_parameter"]
