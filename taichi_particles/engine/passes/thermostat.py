"""Thermostats: after each substep, steer the kinetic temperature of the free particles,

    T = Σ m |v|² / (k_B · dof)        dof = 3N − 3 (momentum kept), 3N for Langevin

towards the target T₀ (a number, or [start, end] ramped linearly over the run):

- "rescale": v ← λ v with λ = √(T₀ / T): exactly T₀ after every substep (equilibration);
- "berendsen": λ = √(1 + (h/τ)(T₀/T − 1)): T relaxes to T₀ with time constant τ
  (Berendsen et al. 1984; it does not give the canonical distribution, only its mean);
- "langevin": each particle's velocity gets the exact Ornstein–Uhlenbeck step of friction 1/τ,

      v ← c v + √((1 − c²) k_B T₀ / m) ξ,   c = e^{−h/τ},   ξ ~ N(0, 1)³,

  the "O" of BAOAB splitting, with ξ from counter-based random numbers of (seed, slot, substep)
  (counter_rng.py), so a run is the same however it is split or parallelised. It samples
  the canonical ensemble (mean temperature T₀).

Velocities alone change, so velocity Verlet still evaluates position-only forces once per step
(`keeps_forces`). The sums are float64 whatever the scene's precision.
"""
import numpy as np
import taichi as ti

from ...registry import register_scene_part
from ..counter_rng import GOLDEN, MASK32, birth_hash, mix32_host, uniform
from ..frozen import Frozen
from ..parts import Part, PartSpec


@register_scene_part(45)
@ti.data_oriented
class Thermostat(Part):
    """One [[thermostats]] entry (module docstring)."""

    type_name = "thermostat"
    uses_clock = True
    keeps_forces = True

    @classmethod
    def from_scene(cls, model) -> list[PartSpec]:
        sim = model.scene.simulation
        duration = sim.step_count() * sim.dt
        return [PartSpec(cls, spec, {"boltzmann": sim.boltzmann, "duration": duration,
                                     "key": mix32_host(sim.seed & MASK32 ^ (k + 1) * GOLDEN & MASK32)},
                         ("thermostats", k))
                for k, spec in enumerate(model.scene.thermostats)]

    @classmethod
    def make(cls, spec: PartSpec, making) -> "Thermostat":
        return cls(spec.params, making.arena, **spec.data)

    def __init__(self, spec, arena, boltzmann: float, duration: float, key: int):
        self.kind_of, self.tau, self.boltzmann, self.key = spec.type, float(spec.tau), float(boltzmann), int(key)
        start, end = spec.temperature if isinstance(spec.temperature, tuple) else (spec.temperature,) * 2
        self.start, self.end, self.duration = float(start), float(end), max(float(duration), 1e-300)
        # float64 constants (a plain float literal in a kernel is float32)
        self.rate, self.kb = Frozen(1.0 / self.tau, ti.f64), Frozen(self.boltzmann, ti.f64)
        self.t_start, self.t_change = Frozen(self.start, ti.f64), Frozen(self.end - self.start, ti.f64)
        self.per_duration, self.two_pi = Frozen(1.0 / self.duration, ti.f64), Frozen(2 * np.pi, ti.f64)
        self.sums = arena.scalar(ti.f64, 2)
        """[Σ m |v|², free particles] after the last substep"""

    @ti.func
    def target(self):
        """T₀ [K] at the end of the substep (the ramp from start to end over the run)."""
        s = ti.min(self.clock.t1[None] * self.per_duration[None], 1.0)
        return self.t_start[None] + self.t_change[None] * s

    @ti.func
    def post_step(self, system, step, h):
        state = system.state
        if ti.static(self.kind_of == "langevin"):
            c = ti.exp(-ti.cast(h, ti.f64) * self.rate[None])
            spread = ti.sqrt((1 - c * c) * self.kb[None] * self.target())
            tick = self.clock.ticks[None]
            for i in range(state.n):
                if state.is_alive(i) and state.get("inv_mass", i) > 0:
                    xi = self.normals(i, tick)
                    scale = spread * ti.sqrt(ti.cast(state.get("inv_mass", i), ti.f64))
                    v = ti.cast(state.v[i], ti.f64) * c + scale * xi
                    state.v[i] = ti.cast(v, state.real)
        else:
            self.sums[0], self.sums[1] = 0.0, 0.0
            for i in range(state.n):
                if state.is_alive(i) and state.get("inv_mass", i) > 0:
                    self.sums[0] += ti.cast(state.get("mass", i) * state.v[i].dot(state.v[i]), ti.f64)
                    self.sums[1] += 1.0
            dof = 3 * self.sums[1] - 3
            now = self.sums[0] / (self.kb[None] * ti.max(dof, 1.0))
            ratio = self.target() / now if now > 0 else 1.0
            scale = ti.sqrt(ratio)
            if ti.static(self.kind_of == "berendsen"):
                scale = ti.sqrt(ti.max(1 + ti.cast(h, ti.f64) * self.rate[None] * (ratio - 1), 0.0))
            for i in range(state.n):
                if state.is_alive(i) and state.get("inv_mass", i) > 0:
                    state.v[i] = ti.cast(ti.cast(state.v[i], ti.f64) * scale, state.real)

    @ti.func
    def normals(self, i, tick):
        """Three standard normal numbers (Box–Muller) for slot i at substep `tick`, float64."""
        h = birth_hash(self.key, i, tick)
        out = ti.Vector.zero(ti.f64, 3)
        for k in ti.static(range(2)):
            u1 = 1.0 - uniform(h, 2 * k, ti.f64)  # (0, 1]: log is finite
            u2 = uniform(h, 2 * k + 1, ti.f64)
            r = ti.sqrt(-2.0 * ti.log(u1))
            out[k] = r * ti.cos(self.two_pi[None] * u2)
            if ti.static(k == 0):
                out[2] = r * ti.sin(self.two_pi[None] * u2)
        return out
