"""Collider registry. A collider has a `Params` model and two `@ti.func`s:
`contact_force(x, v, f, m) -> f` (resting contact, called in every force
evaluation) and `respond(x, v) -> (x, v)` (after each step)."""

from ..registry import registry

COLLIDERS, register_collider = registry("type_name")
"""Collider types usable in `[[colliders]]` entries; `@register_collider("name")` adds one."""
