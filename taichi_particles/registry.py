"""Name → class tables of the parts a scene names: forces, colliders, integrators, emitter shapes.

The tables live here, below every layer, so the scene schema can check a name
(`[[forces]] type = "drag"`) without importing the engine that fills them: each
engine module registers its classes when it is imported (the package imports them all).
"""


def registry(attribute: str):
    """A new table and its class decorator `register(name)`, which stores the
    class under `name` and sets `cls.<attribute> = name`."""
    table: dict[str, type] = {}

    def register(name: str):
        def add(cls):
            setattr(cls, attribute, name)
            table[name] = cls
            return cls

        return add

    return table, register


def checked(add, decorator: str, bases, what: str):
    """The class decorator `add` (a table's `register(name)`), first checking that the class derives
    from `bases`: otherwise a TypeError "<decorator>: 'Cls' is not <what>" (the engine's
    register_force, register_collider, register_integrator and register_emitter_shape)."""
    def register(cls):
        if not (isinstance(cls, type) and issubclass(cls, bases)):
            raise TypeError(f"{decorator}: {getattr(cls, '__name__', cls)!r} is not {what}")
        return add(cls)

    return register


FORCES, register_force = registry("type_name")
"""Force types usable in `[[forces]]` entries, by name; `@register_force("name")` adds one."""
COLLIDERS, register_collider = registry("type_name")
"""Collider types usable in `[[colliders]]` entries; `@register_collider("name")` adds one."""
INTEGRATORS, register_integrator = registry("name")
"""Integrators usable as `integrator = "<name>"`; `@register_integrator("name")` adds one."""
EMITTER_SHAPES, register_emitter_shape = registry("type_name")
"""Emitter shapes usable as `[[emitters]] shape = { type = "<name>", ... }`; `@register_emitter_shape("name")`
adds one (engine/emitters/shapes/)."""
SCENE_PARTS: dict[type, int] = {}
"""Part classes whose parts the scene's structure implies rather than an entry naming their
type (springs, strain limits, aging, emitters), each with its place in the step's order:
the build stage asks each, in that order, for `from_scene(model)` (engine/build.py)."""


def register_scene_part(order: int):
    """Class decorator: list the class in SCENE_PARTS at `order` (lower: earlier in the step's
    lists of n-ary forces and passes)."""
    def add(cls):
        SCENE_PARTS[cls] = order
        return cls

    return add
