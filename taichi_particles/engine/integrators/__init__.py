"""Integrators. To add one: a small module with a class derived from
`StagedIntegrator` and decorated by `@register_integrator("name")` (see
symplectic_euler.py), imported below."""
from . import explicit_euler, implicit_euler, midpoint, rk4, symplectic_euler, verlet  # noqa: F401
from .base import INTEGRATORS, Integrator, StagedIntegrator, register_integrator

__all__ = ["INTEGRATORS", "Integrator", "StagedIntegrator", "register_integrator"]
