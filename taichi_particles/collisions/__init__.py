"""Colliders. To add one: a small module with a class decorated by
`@register_collider("name")`, imported below."""
from .base import COLLIDERS, register_collider
from . import plane  # noqa: F401  (registers "plane")

__all__ = ["COLLIDERS", "register_collider"]
