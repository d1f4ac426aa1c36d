"""Passes of a step that are neither forces nor the integrator: aging (particles die at their
lifespan, aging.py) and strain limiting of cloth (strain_limit.py)."""
from . import aging, strain_limit  # noqa: F401  (register their parts: registry.SCENE_PARTS)
