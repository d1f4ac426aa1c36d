"""Per-particle state: the record's attributes (record.py) as structure-of-arrays
Taichi fields, or as compile-time constants where the scene does not need a field."""

import numpy as np
import taichi as ti

from .frozen import Frozen
from .record import RECORD, field_dtype, numpy_dtype, storage_dtype, taichi_type


def _uniform(values: np.ndarray) -> bool:
    return len(values) == 0 or bool(np.all(values == values[:1]))


@ti.data_oriented
class State:
    """Every slot's record attributes; `capacity` slots, float type `real`.

    `initial` holds each attribute's starting values (see build.initial_values);
    `written` names the attributes some pass changes during a run. An attribute
    that is written, or differs between slots, becomes a field (`state.x`,
    `state.mass`, ...); any other one is a constant compiled into the kernels.
    Read either kind in a @ti.func with `state.get("mass", i)`."""

    def __init__(self, capacity: int, real, arena, initial: dict[str, np.ndarray], written: set[str]):
        self.n, self.real = capacity, real
        self.initial = initial
        self.written = frozenset(written) | {"x", "v"}
        self.fields, self.constants, self.frozen = {}, {}, {}
        for name, attribute in RECORD.items():
            values = initial.get(name)
            if values is None:
                values = np.broadcast_to(np.asarray(attribute.default, np.float64), (capacity,) + ((3,) if attribute.width == 3 else ()))
                initial[name] = values
            if name in self.written or not _uniform(values):
                dtype = taichi_type(attribute, real)
                field = arena.vector(3, dtype, capacity) if attribute.width == 3 else arena.scalar(dtype, capacity)
                self.fields[name] = field
                setattr(self, name, field)
            else:
                first = values[0] if len(values) else np.asarray(attribute.default)
                self.constants[name] = tuple(float(c) for c in first) if attribute.width == 3 else float(first)
                self.frozen[name] = Frozen(self.constants[name], taichi_type(attribute, real))
        self.stale = False
        """steps were taken since the looks (ages, emitters' colours: model.looks) were computed:
        `values` calls `refresh` (set by the system) first"""
        self.refresh = lambda: None
        self.frame_keys = tuple(name for name, a in RECORD.items()
                                if a.recorded == "always" or (a.recorded == "changed" and name in self.written))
        """attributes in every recorded frame (x, v, alive, and those a pass changes)"""

    def is_field(self, name: str) -> bool:
        return name in self.fields

    @property
    def numpy_float(self):
        return numpy_dtype(self.real)

    @ti.func
    def get(self, name: ti.template(), i):
        """Attribute `name` of slot i: a field read, or the scene's constant."""
        if ti.static(name in self.constants):
            return self.frozen[name][None]
        else:
            return ti.static(self.fields[name])[i]

    @ti.func
    def is_alive(self, i):
        """Whether slot i holds a living particle (a constant when no slot can be dead)."""
        if ti.static("alive" in self.constants):
            return ti.static(self.constants["alive"] != 0)
        else:
            return self.alive[i] != 0

    def load(self) -> None:
        """Write every field's initial values (after the arena is finalised)."""
        if self.n == 0:
            return  # an empty scene's fields are padded to one unused slot
        for name, field in self.fields.items():
            field.from_numpy(np.ascontiguousarray(self.initial[name], dtype=field_dtype(RECORD[name], self.real)))

    def values(self, name: str) -> np.ndarray:
        """Current values of one attribute as numpy, (n,) or (n, 3); copied off the device when a
        field (after computing the looks, when stale)."""
        attribute = RECORD[name]
        dtype = storage_dtype(attribute, self.real)
        if self.stale:
            self.stale = False
            self.refresh()
        if name in self.fields:
            return self.fields[name].to_numpy()[: self.n].astype(dtype, copy=False)
        shape = (self.n, 3) if attribute.width == 3 else (self.n,)
        return np.full(shape, self.constants[name], dtype=dtype)

    def frame_bytes(self) -> int:
        """Bytes of one recorded frame."""
        per_slot = sum(RECORD[k].width * np.dtype(storage_dtype(RECORD[k], self.real)).itemsize for k in self.frame_keys)
        return per_slot * self.n

    def snapshot(self) -> dict[str, np.ndarray]:
        """The recorded frame now: {name: array} for `frame_keys`."""
        return {name: self.values(name) for name in self.frame_keys}
