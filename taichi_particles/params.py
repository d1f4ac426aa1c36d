"""Tunable parameters live in 0-d Taichi fields, so changing them never recompiles."""

import taichi as ti
from pydantic import BaseModel, ConfigDict, model_validator

from .types import check_number


class ParamsModel(BaseModel):
    """Base of a force's or collider's parameter model (unknown keys are errors).

    Declare numbers as `types.Real`, `types.Vec3`, ...; a plain `float` or `int`
    field refuses strings and booleans too, so a hand-written model is as strict.
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_text_or_bool_numbers(cls, data):
        if isinstance(data, dict):
            for name, field in cls.model_fields.items():
                if field.annotation in (float, int) and name in data:
                    check_number(data[name], name)
        return data


@ti.data_oriented
class Parametric:
    """Creates one 0-d field per parameter of `Params` and keeps them in sync.

    A scalar parameter becomes `ti.field(real, ())`, a 3-vector a
    `ti.Vector.field(3, real, ())`; read them in a `@ti.func` as `self.kd[None]`.
    """

    Params: type[ParamsModel]

    def __init__(self, params: ParamsModel, real, arena):
        self.params = params
        for name, value in params.model_dump().items():
            if isinstance(value, (list, tuple)):
                setattr(self, name, arena.vector(len(value), real))
            else:
                setattr(self, name, arena.scalar(real))

    def upload(self) -> None:
        """Write every parameter into its field (after the arena is finalised)."""
        for name, value in self.params.model_dump().items():
            self.set(name, value)

    def set(self, name: str, value) -> None:
        """Change a parameter of the running simulation (validated; no recompile)."""
        data = self.params.model_dump()
        data[name] = value
        self.params = type(self.params).model_validate(data)
        getattr(self, name)[None] = self.prepare(name, getattr(self.params, name))

    def prepare(self, name: str, value):
        """Hook to transform a validated value before it is stored (e.g. normalise)."""
        return value
