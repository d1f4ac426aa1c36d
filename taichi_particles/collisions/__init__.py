"""Colliders. To add one: a small module with a class derived from `Collider` and
decorated by `@register_collider("name")`, imported below."""
from .base import COLLIDERS, Collider, register_collider
from . import plane  # noqa: F401  (registers "plane")

__all__ = ["COLLIDERS", "Collider", "register_collider"]
