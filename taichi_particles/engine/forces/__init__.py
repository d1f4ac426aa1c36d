"""Forces. To add one: write a small class in a module here (see unary.py for a
unary force, springs.py for an n-ary one), decorate it with
`@register_force("name")`, and import the module below."""
from . import aerodynamic  # noqa: F401  (registers aerodynamic)
from . import central  # noqa: F401  (registers central_gravity, harmonic_trap)
from . import coulomb  # noqa: F401  (registers coulomb)
from . import flows  # noqa: F401  (registers turbulence, vortex)
from . import gravitation  # noqa: F401  (registers gravitation)
from . import lennard_jones  # noqa: F401  (registers lennard_jones)
from . import thermal  # noqa: F401  (registers buoyancy)
from . import unary  # noqa: F401  (registers gravity, drag, wind)
from .base import FORCES, NaryForce, ParamsModel, UnaryForce, register_force
from .springs import Springs

__all__ = ["FORCES", "NaryForce", "ParamsModel", "UnaryForce", "register_force", "Springs"]
