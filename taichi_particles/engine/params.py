"""Tunable parameters live in 0-d Taichi fields, so changing them never recompiles."""

import numpy as np
import taichi as ti
from pydantic import BaseModel, ConfigDict, model_validator
from taichi.lang.util import to_numpy_type

from ..types import check_number
from .frozen import Frozen
from .parts import Part, PartSpec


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
class Parametric(Part):
    """A part with tunable parameters (forces, colliders): creates one 0-d field per parameter
    of `Params` and keeps them in sync.

    A scalar parameter becomes `ti.field(real, ())`, a 3-vector a
    `ti.Vector.field(3, real, ())`; read them in a `@ti.func` as `self.kd[None]`.

    Batched worlds (batch.py): a class with `per_world = True` reads its parameters as
    `self.param("kd", i)`, particle i's world's value. In an arena of K > 1 worlds of n
    slots its fields get shape (K,) and `param` reads entry w of particle i's world
    (fields.WorldLayout); with one world it reads the 0-d field, so single-world kernels are
    unchanged. A class without it keeps 0-d fields: its parameters are shared by every world.
    """

    Params: type[ParamsModel]
    per_world = False
    """whether the @ti.funcs read parameters through `param(name, i)` (so worlds can differ)"""

    @classmethod
    def spec_for(cls, params: ParamsModel, model, where: tuple) -> PartSpec:
        """The PartSpec of a scene entry of this type with validated `params` (model: the Model
        being built, for a part that needs its topology, such as aerodynamic's triangles; for a
        conservative force remade from a recording (energy.py), the recording's Header, which
        says the species_names too)."""
        return PartSpec(cls, params, {}, where)

    @classmethod
    def make(cls, spec: PartSpec, making) -> "Parametric":
        return cls(spec.params, making.real, making.arena)

    def __init__(self, params: ParamsModel, real, arena):
        self.params, self.real = params, real
        self.layout = arena.layout
        """the arena's worlds (fields.WorldLayout)"""
        self.worlds = self.layout.worlds if self.per_world else 1
        """worlds this object's fields hold a value for (1: 0-d fields)"""
        self.world_params = [params] * self.worlds
        """each world's validated parameters (world w's values are world_params[w])"""
        shape = () if self.worlds == 1 else (self.worlds,)
        for name, value in params.model_dump().items():
            if isinstance(value, (list, tuple)):
                setattr(self, name, arena.vector(len(value), real, shape))
            else:
                setattr(self, name, arena.scalar(real, shape))

    @ti.func
    def param(self, name: ti.template(), i):
        """Parameter `name` for particle slot i: the 0-d field, or entry w of its (K,) field,
        w = the world being looped over (WorldLayout.current) or i // n."""
        # self.__dict__[name]: the field, or the constant `freeze` put there (read at compile time)
        if ti.static(self.worlds == 1):
            return self.__dict__[name][None]
        elif ti.static(self.layout.in_world_loop):
            return self.__dict__[name][self.layout.current]
        else:
            return self.__dict__[name][i // ti.static(self.layout.size)]

    def upload(self) -> None:
        """Write every parameter into its field (after the arena is finalised)."""
        for name, value in self.params.model_dump().items():
            self.set(name, value)

    def set(self, name: str, value, world: int | None = None) -> None:
        """Change a parameter of the running simulation (validated; no recompile): in every
        world, or only in `world` (0 ≤ world < K, batched worlds)."""
        worlds = range(self.worlds) if world is None else [world]
        for w in worlds:
            data = self.world_params[w].model_dump()
            data[name] = value
            self.world_params[w] = type(self.params).model_validate(data)
        self.params = self.world_params[0]
        field = getattr(self, name)
        if self.worlds == 1:
            field[None] = self.prepare(name, getattr(self.params, name))
        elif world is None:  # one copy for all K worlds
            stored = np.asarray(self.prepare(name, getattr(self.params, name)), dtype=to_numpy_type(field.dtype))
            field.from_numpy(np.ascontiguousarray(np.broadcast_to(stored, field.shape + stored.shape)))
        else:
            field[world] = self.prepare(name, getattr(self.world_params[world], name))

    def freeze(self) -> None:
        """Replace each parameter field by its current value, compiled in (frozen.py)."""
        for name in self.params.model_dump():
            setattr(self, name, Frozen(self.prepare(name, getattr(self.params, name)), self.real))

    def prepare(self, name: str, value):
        """Hook to transform a validated value before it is stored (e.g. normalise)."""
        return value
