"""Passes of a step that are neither forces nor the integrator: aging (particles die at their
lifespan, aging.py), strain limiting of cloth (strain_limit.py) and periodic boundaries
(periodic.py), and thermostats (thermostat.py)."""
from . import aging, periodic, strain_limit, thermostat  # noqa: F401  (register their parts: registry.SCENE_PARTS)
