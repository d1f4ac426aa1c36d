"""Thermal forces: what makes hot air (fire, smoke) rise.

**buoyancy**: f = m β (T − T_ambient) up, with T the particle's temperature [K]
(the record's `temperature`, written by emitters and effects; 0 K where nothing
writes it) and up a unit vector. β [m/s²/K] is the acceleration per kelvin of
excess temperature: for an ideal gas parcel in air at T_ambient, β ≈ g / T_ambient.
A particle colder than the ambient sinks.
"""
import taichi as ti
from pydantic import Field, field_validator

from ...types import Real, Vec3
from .base import ParamsModel, UnaryForce, register_force
from .flows import _not_zero, _unit


@register_force("buoyancy")
class Buoyancy(UnaryForce):
    """Buoyancy f = m β (T − T_ambient) up [N]."""

    reads = ("temperature",)

    class Params(ParamsModel):
        beta: Real = Field(default=0.03, ge=0)
        """β: acceleration per kelvin above ambient [m/s²/K], ≥ 0"""
        ambient: Real = 0.0
        """T_ambient: temperature of the surrounding air [K]"""
        up: Vec3 = (0.0, 1.0, 0.0)
        """the direction hot particles rise in (normalised)"""

        @field_validator("up")
        @classmethod
        def _up_not_zero(cls, v):
            return _not_zero(v)

    def prepare(self, name: str, value):
        """`up` is stored normalised."""
        return _unit(value) if name == "up" else value

    @ti.func
    def force(self, i, x, v, m):
        temperature = ti.cast(self.state.get("temperature", i), self.state.real)  # T [K]
        return m * self.beta[None] * (temperature - self.ambient[None]) * self.up[None]
