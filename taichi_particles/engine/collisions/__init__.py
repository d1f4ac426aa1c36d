"""Colliders. To add one: a small module with a class derived from `Collider` (or
`SurfaceCollider`, which applies the point-plane rules to a signed distance) and
decorated by `@register_collider("name")`, imported below."""
from . import box  # noqa: F401  (registers "box")
from . import plane  # noqa: F401  (registers "plane")
from . import sphere  # noqa: F401  (registers "sphere")
from .base import COLLIDERS, Collider, SurfaceCollider, register_collider

__all__ = ["COLLIDERS", "Collider", "SurfaceCollider", "register_collider"]
