"""Passes of a step that are neither forces nor the integrator: aging (particles die at their
lifespan, aging.py) and strain limiting of cloth (strain_limit.py)."""
