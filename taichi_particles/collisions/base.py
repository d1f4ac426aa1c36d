"""Collider registry. A collider has a `Params` model and two `@ti.func`s:
`contact_force(x, v, f, m) -> f` (resting contact, called in every force
evaluation) and `respond(x, v) -> (x, v)` (after each step)."""

COLLIDERS: dict[str, type] = {}


def register_collider(name: str):
    """Class decorator: make a collider usable as `type = "<name>"`."""

    def register(cls):
        cls.type_name = name
        COLLIDERS[name] = cls
        return cls

    return register
