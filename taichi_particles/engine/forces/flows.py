"""Wind beyond a constant: air velocity fields u(x, t) [m/s] that push particles with
f = k u (the course notes' wind, with a field in place of the constant). Pair them
with drag, f = −k_d v, for particles that follow the air.

**turbulence** (curl noise, Bridson et al. 2007): u = ∇ × ψ for a smooth vector
potential ψ, so ∇·u = 0 by construction. Here ψ is a sum of J plane waves with
pseudo-random unit directions d̂_j, polarisations c_j ⊥ d̂_j, frequencies w_j and
phases φ_j, drawn with numpy from `seed` (`waves`):

    θ_j = (π/s) d̂_j·x + w_j·speed·t + φ_j
    ψ   = Σ_j (A s/π) (c_j × d̂_j) sin θ_j
    u   = ∇ × ψ = Σ_j cos θ_j (π/s) d̂_j × (A s/π)(c_j × d̂_j) = A Σ_j c_j cos θ_j

(the curl taken analytically). ∇·u = −A (π/s) Σ_j (d̂_j·c_j) sin θ_j = 0 as d̂_j ⊥ c_j.
Half a wavelength is s (`scale`, the eddy size); ½ Σ_j |c_j|² = 1, so the rms speed
over space is A (`amplitude`).

**vortex** (Lamb–Oseen): about the line through `center` along `axis` â, with
r⊥ = (x − c) − â((x − c)·â), r⊥ = |r⊥| and θ̂ = â × r⊥/r⊥,

    u = Γ/(2π r⊥) (1 − exp(−r⊥²/r_c²)) θ̂ = Γ/(2π r_c²) g(r⊥²/r_c²) (â × r⊥),   g(q) = (1 − e^{−q})/q,

a solid-body core of radius r_c (u → 0 on the axis) and a free vortex outside
(circulation Γ(1 − exp(−R²/r_c²)) on a circle of radius R).
"""
import math

import numpy as np
import taichi as ti
from pydantic import Field, field_validator

from ...types import Int, Real, Vec3, norm
from ..frozen import Frozen
from .base import ParamsModel, UnaryForce, register_force

WAVES = 16
"""J: plane waves in the turbulence potential"""
STREAM = 0x7475726200
"""mixed into the seed, so turbulence draws never repeat the scene's position draws"""
SERIES_BELOW = 1e-3
"""g(q) = (1 − e^{−q})/q by its series 1 − q/2 + q²/6 below this q (no 0/0 on the axis)"""


def waves(seed: int):
    """The turbulence's random waves for `seed`: directions d̂ (J, 3), unit; polarisations
    c (J, 3), c_j ⊥ d̂_j, ½ Σ|c_j|² = 1; frequencies w (J,) in ±[0.5, 1.5]; phases φ (J,) [rad]."""
    rng = np.random.default_rng([STREAM, seed])
    d = rng.standard_normal((WAVES, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    c = rng.standard_normal((WAVES, 3))
    c -= np.sum(c * d, axis=1, keepdims=True) * d
    c *= math.sqrt(2.0 / np.sum(c * c))
    w = rng.uniform(0.5, 1.5, WAVES) * rng.choice([-1.0, 1.0], WAVES)
    phi = rng.uniform(0.0, 2.0 * math.pi, WAVES)
    return d, c, w, phi


def _params(cls, params):
    return params if isinstance(params, cls.Params) else cls.Params.model_validate(params)


def turbulence_velocity(params, x, t: float) -> np.ndarray:
    """u(x, t) [m/s], (N, 3), of a turbulence force's params (model or dict) at positions
    x [m], (N, 3), time t [s]: the device formula in numpy (float64)."""
    p = _params(Turbulence, params)
    d, c, w, phi = waves(p.seed)
    theta = (math.pi / p.scale) * (np.asarray(x, np.float64) @ d.T) + w * (p.speed * t) + phi  # (N, J)
    return p.amplitude * np.cos(theta) @ c


def vortex_velocity(params, x) -> np.ndarray:
    """u(x) [m/s], (N, 3), of a vortex force's params (model or dict) at x [m], (N, 3), in numpy."""
    p = _params(Vortex, params)
    a = np.asarray(p.axis, np.float64) / norm(p.axis)
    r = np.asarray(x, np.float64) - np.asarray(p.center, np.float64)
    rp = r - (r @ a)[:, None] * a
    q = np.sum(rp * rp, axis=1) / p.falloff**2
    g = np.where(q > 0, -np.expm1(-q) / np.where(q > 0, q, 1.0), 1.0)
    return (p.strength / (2 * math.pi * p.falloff**2) * g)[:, None] * np.cross(a, rp)


def _not_zero(v):
    if norm(v) < 1e-12:
        raise ValueError("must not be the zero vector")
    return v


def _unit(v):
    return tuple(c / norm(v) for c in v)


@register_force("turbulence")
class Turbulence(UnaryForce):
    """Curl-noise wind f = k u(x, t), u = ∇ × ψ(x/s, speed·t) (module docstring)."""

    uses_clock = True

    class Params(ParamsModel):
        amplitude: Real = Field(default=1.0, ge=0)
        """A: rms speed of u [m/s]"""
        scale: Real = Field(default=1.0, gt=0)
        """s: eddy size [m] (half a wavelength)"""
        speed: Real = 1.0
        """how fast the pattern evolves [1/s] (0: frozen in time)"""
        k: Real = Field(default=0.1, ge=0)
        """coupling [N·s/m], as for wind"""
        seed: Int = Field(default=0, ge=0)
        """picks the random waves (changing it redraws them; no recompile)"""

    def __init__(self, params, real, arena):
        super().__init__(params, real, arena)
        self.real, self.pi, self.two_pi = real, Frozen(math.pi, real), Frozen(2 * math.pi, ti.f64)
        self.direction = arena.vector(3, real, WAVES)
        """d̂_j, (J, 3)"""
        self.polarisation = arena.vector(3, real, WAVES)
        """c_j, (J, 3)"""
        self.frequency = arena.scalar(ti.f64, WAVES)
        """w_j, (J,)"""
        self.phase = arena.scalar(ti.f64, WAVES)
        """φ_j [rad], (J,)"""

    def upload(self) -> None:
        super().upload()
        self._upload_waves()

    def set(self, name: str, value) -> None:
        super().set(name, value)
        if name == "seed":
            self._upload_waves()

    def _upload_waves(self) -> None:
        d, c, w, phi = waves(self.params.seed)
        dtype = np.float64 if self.real == ti.f64 else np.float32
        self.direction.from_numpy(d.astype(dtype))
        self.polarisation.from_numpy(c.astype(dtype))
        self.frequency.from_numpy(w)
        self.phase.from_numpy(phi)

    @ti.func
    def velocity(self, x):
        """u(x, t) [m/s] at the start of the substep; the time part of θ_j in float64."""
        t = self.clock.now()
        speed = ti.cast(self.speed[None], ti.f64)
        wavenumber = self.pi[None] / self.scale[None]  # π/s [1/m]
        u = ti.Vector.zero(self.real, 3)
        for j in range(WAVES):
            clock_phase = self.frequency[j] * speed * t + self.phase[j]  # w_j·speed·t + φ_j, f64
            clock_phase -= self.two_pi[None] * ti.floor(clock_phase / self.two_pi[None])  # in [0, 2π)
            theta = wavenumber * self.direction[j].dot(x) + ti.cast(clock_phase, self.real)
            u += self.polarisation[j] * ti.cos(theta)
        return self.amplitude[None] * u

    @ti.func
    def force(self, i, x, v, m):
        return self.k[None] * self.velocity(x)


@register_force("vortex")
class Vortex(UnaryForce):
    """Lamb–Oseen vortex wind f = k u(x) (module docstring)."""

    class Params(ParamsModel):
        center: Vec3 = (0.0, 0.0, 0.0)
        """c: a point on the axis [m]"""
        axis: Vec3 = (0.0, 1.0, 0.0)
        """â: the axis direction (normalised; the air turns right-handed about it for Γ > 0)"""
        strength: Real = 1.0
        """Γ: circulation far from the axis [m²/s]"""
        falloff: Real = Field(default=0.5, gt=0)
        """r_c: core radius [m], > 0"""
        k: Real = Field(default=0.1, ge=0)
        """coupling [N·s/m], as for wind"""

        @field_validator("axis")
        @classmethod
        def _axis_not_zero(cls, v):
            return _not_zero(v)

    def __init__(self, params, real, arena):
        super().__init__(params, real, arena)
        self.two_pi = Frozen(2 * math.pi, real)

    def prepare(self, name: str, value):
        """The axis is stored normalised."""
        return _unit(value) if name == "axis" else value

    @ti.func
    def velocity(self, x):
        """u(x) [m/s]: Γ/(2π r_c²) g(r⊥²/r_c²) (â × r⊥)."""
        a, rc = self.axis[None], self.falloff[None]
        r = x - self.center[None]
        rp = r - a.dot(r) * a  # r⊥
        q = rp.dot(rp) / (rc * rc)
        g = ti.select(q < SERIES_BELOW, 1 - q / 2 + q * q / 6,
                      (1 - ti.exp(-q)) / ti.max(q, SERIES_BELOW))
        return self.strength[None] / (self.two_pi[None] * rc * rc) * g * a.cross(rp)

    @ti.func
    def force(self, i, x, v, m):
        return self.k[None] * self.velocity(x)
