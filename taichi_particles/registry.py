"""Name → class tables for forces, colliders and integrators."""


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
