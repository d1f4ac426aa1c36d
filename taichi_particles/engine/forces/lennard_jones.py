"""Lennard-Jones: the pair potential of noble-gas atoms, and the classroom's model liquid.

With s = σ / r (r = |x_i − x_j|),

    U(r) = 4ε (s¹² − s⁶)                         [J]    minimum −ε at r = 2^{1/6} σ
    f_i  = 24ε (2 s¹² − s⁶) / r² · (x_i − x_j)   [N]    (f = −∇U)

cut off at rc (default 2.5 σ). `shift` says what happens at rc:

- "none": U and f jump to 0 there (LAMMPS's lj/cut; energy drifts a little at each crossing);
- "energy": U(r) − U(rc), so U is continuous (the force still jumps);
- "force": f(r) − f(rc) along r̂, and U(r) − U(rc) + (r − rc) F(rc), F(rc) = 24ε(2 s_c¹² − s_c⁶)/rc:
  both continuous, the choice for long NVE runs.

Mixtures: with `[[particles]] species = "B"` on some groups, each pair of species (a, b) has
its own ε_ab, σ_ab and rc_ab. `species = { A = { epsilon, sigma }, ... }` gives each species'
own values (a species not listed has the entry's `epsilon` and `sigma`) and unlike pairs are
mixed by the Lorentz–Berthelot rules

    σ_ab = (σ_a + σ_b) / 2        ε_ab = √(ε_a ε_b)

unless `pairs = { "A-B" = { epsilon, sigma, cutoff } }` says otherwise (Kob–Andersen's mixture
is not Lorentz–Berthelot: scenes/kob_andersen.toml). rc_ab is the pair's `cutoff`, else the
entry's `cutoff`, else 2.5 σ_ab; the shifts are each pair's own.

In reduced units (ε = σ = m = 1, k_B = 1) time is in σ √(m/ε), temperature in ε/k_B:
LAMMPS's in.lj benchmark is fcc at density 0.8442 and T = 1.44 with dt = 0.005.
"""
import itertools
import math
from typing import Literal

import numpy as np
import taichi as ti
from pydantic import Field, model_validator
from taichi.lang.util import to_numpy_type

from ...errors import SceneError
from ...types import Real
from ..parts import PartSpec
from .base import ParamsModel, register_force
from .spatial import SpatialForce


class SpeciesLJ(ParamsModel):
    epsilon: Real = Field(gt=0)
    """ε_a [J], > 0"""
    sigma: Real = Field(gt=0)
    """σ_a [m], > 0"""


class PairLJ(ParamsModel):
    epsilon: Real | None = Field(default=None, gt=0)
    """ε_ab [J] (default √(ε_a ε_b))"""
    sigma: Real | None = Field(default=None, gt=0)
    """σ_ab [m] (default (σ_a + σ_b) / 2)"""
    cutoff: Real | None = Field(default=None, gt=0)
    """rc_ab [m] (default the entry's cutoff, else 2.5 σ_ab)"""


def pair_species(params) -> set[str]:
    """The species named by params.pairs' keys."""
    return {name for key in params.pairs for name in pair_names(key)}


def table_entries(params, names: list[str]) -> list[tuple[tuple[str, str], tuple[float, float, float]]]:
    """((a, b), (σ_ab, ε_ab, rc_ab)) for each pair a ≤ b of the species `names` (none: one entry
    of the table's own epsilon, sigma and cutoff), by the mixing rules unless `pairs` says."""
    def own(name):
        given = params.species.get(name)
        return (given.sigma, given.epsilon) if given is not None else (params.sigma, params.epsilon)

    entries = []
    for a, b in itertools.combinations_with_replacement(names or ["*"], 2):
        (sigma_a, epsilon_a), (sigma_b, epsilon_b) = own(a), own(b)
        given = params.pairs.get(f"{a}-{b}") or params.pairs.get(f"{b}-{a}") or PairLJ()
        sigma = given.sigma if given.sigma is not None else (sigma_a + sigma_b) / 2  # Lorentz
        epsilon = given.epsilon if given.epsilon is not None else math.sqrt(epsilon_a * epsilon_b)  # Berthelot
        rc = next(c for c in (given.cutoff, params.cutoff, 2.5 * sigma) if c is not None)
        entries.append(((a, b), (sigma, epsilon, rc)))
    return entries


def pair_names(key: str) -> tuple[str, str]:
    """("A", "B") of a pairs key "A-B" (a ValueError for any other shape)."""
    names = key.split("-")
    if len(names) != 2 or not all(names):
        raise ValueError(f'pairs: key {key!r} is not two species names joined by "-", such as "A-B"')
    return names[0], names[1]


@register_force("lennard_jones")
@ti.data_oriented
class LennardJones(SpatialForce):
    class Params(ParamsModel):
        epsilon: Real = Field(default=1.0, gt=0)
        """ε: depth of the well [J], > 0"""
        sigma: Real = Field(default=1.0, gt=0)
        """σ: where U crosses zero [m], > 0"""
        cutoff: Real | None = Field(default=None, gt=0)
        """rc [m]: pairs farther apart feel nothing (default 2.5 σ)"""
        shift: Literal["none", "energy", "force"] = "none"
        """what U and f do at rc (see the module docstring)"""
        species: dict[str, SpeciesLJ] = Field(default_factory=dict)
        """each species' own ε and σ (mixtures; pairs mixed by Lorentz–Berthelot)"""
        pairs: dict[str, PairLJ] = Field(default_factory=dict)
        """"A-B" = { epsilon, sigma, cutoff }: a pair's own values instead of the mixing rules"""

        @model_validator(mode="after")
        def _reasonable_cutoffs(self):
            for a, b in [pair_names(key) for key in self.pairs]:
                if f"{b}-{a}" in self.pairs and a != b:
                    raise ValueError(f'pairs: "{a}-{b}" and "{b}-{a}" are the same pair; give it once')
            for (a, b), (sigma, _, rc) in table_entries(self, sorted(self.species.keys() | pair_species(self))):
                if rc < sigma:
                    what = "cutoff" if a == b == "*" else f'pair "{a}-{b}": cutoff'
                    raise ValueError(f"{what}: {rc:g} is below sigma = {sigma:g}, inside the repulsive core")
            return self

    @classmethod
    def cutoff(cls, params) -> float:
        names = sorted(params.species.keys() | pair_species(params))
        return max(rc for _, (_, _, rc) in table_entries(params, names))

    @classmethod
    def spec_for(cls, params, model, where: tuple) -> PartSpec:
        """The entry's spec with the scene's species (model: the Model, or a recording's Header)."""
        names = list(model.species_names)
        for name in sorted(params.species.keys() | pair_species(params)):
            if name not in names:
                key = "species" if name in params.species else "pairs"
                raise SceneError(where + (key,), f"names species {name!r}, which no [[particles]] group has "
                                                 f"(the scene's: {', '.join(names)})")
        return PartSpec(cls, params, {"species_names": names}, where)

    @classmethod
    def make(cls, spec: PartSpec, making) -> "LennardJones":
        return cls(spec.params, making.real, making.arena, spec.data.get("species_names", ["A"]))

    def prepare(self, name: str, value):
        return 0.0 if name in ("shift", "species", "pairs") else value  # compile-time choices, not numbers

    def __init__(self, params, real, arena, species_names=("A",)):
        super().__init__(params.model_copy(update={"cutoff": type(self).cutoff(params)}), real, arena)
        self.shift_kind = params.shift
        self.species_names = list(species_names)
        self.mixture = bool(params.species or params.pairs) and len(self.species_names) > 1
        """per-pair tables (S × S fields, S species), compiled in only for a mixture"""
        if self.mixture:
            size = (len(self.species_names),) * 2
            self.pair_epsilon, self.pair_sigma2, self.pair_rc2 = (arena.scalar(real, size) for _ in range(3))

        self.entries = table_entries(params, self.species_names) if self.mixture else []
        """((a, b), (σ_ab, ε_ab, rc_ab)) of every pair of species (a mixture's; its own cutoffs)"""

    def set(self, name: str, value, world: int | None = None) -> None:
        if self.mixture:
            raise ValueError(f"{name}: a mixture's per-pair tables are fixed for the run; make a new Simulation")
        super().set(name, value, world)

    def upload(self) -> None:
        for name, value in self.params.model_dump().items():
            super().set(name, value)
        s = len(self.species_names)
        if self.mixture:
            tables = np.zeros((3, s, s))
            for (a, b), (sigma, epsilon, rc) in self.entries:
                i, j = self.species_names.index(a), self.species_names.index(b)
                tables[:, i, j] = tables[:, j, i] = epsilon, sigma * sigma, rc * rc
            for field, values in zip((self.pair_epsilon, self.pair_sigma2, self.pair_rc2), tables):
                field.from_numpy(values.astype(to_numpy_type(field.dtype)))

    @ti.func
    def coefficients(self, i, j):
        """(ε, σ², rc²) of the pair i, j: the entry's own, or its species pair's from the tables."""
        epsilon, sigma2, rc2 = self.epsilon[None], self.sigma[None] * self.sigma[None], self.rc2[None]
        if ti.static(self.mixture):
            a, b = ti.cast(self.state.get("species", i), ti.i32), ti.cast(self.state.get("species", j), ti.i32)
            epsilon, sigma2, rc2 = self.pair_epsilon[a, b], self.pair_sigma2[a, b], self.pair_rc2[a, b]
        return epsilon, sigma2, rc2

    @ti.func
    def terms(self, sigma2, r2):
        """(s⁶, s¹²) with s = σ/r at σ² = sigma2, r² = r2."""
        s2 = sigma2 / r2
        s6 = s2 * s2 * s2
        return s6, s6 * s6

    @ti.func
    def magnitude_at_cutoff(self, epsilon, sigma2, rc2):
        """F(rc) = 24ε (2 s_c¹² − s_c⁶) / rc [N], the force's size at the cutoff."""
        s6, s12 = self.terms(sigma2, rc2)
        return 24 * epsilon * (2 * s12 - s6) / ti.sqrt(rc2)

    @ti.func
    def pair_force(self, i, j, d, r2):
        epsilon, sigma2, rc2 = self.coefficients(i, j)
        s6, s12 = self.terms(sigma2, r2)
        scale = 24 * epsilon * (2 * s12 - s6) / r2
        if ti.static(self.shift_kind == "force"):
            scale -= self.magnitude_at_cutoff(epsilon, sigma2, rc2) / ti.sqrt(r2)
        if ti.static(self.mixture):  # each pair its own cutoff (the lists reach the largest)
            scale = scale if r2 < rc2 else ti.zero(scale)
        return scale * d

    @ti.func
    def pair_potential(self, i, j, r2):
        epsilon, sigma2, rc2 = self.coefficients(i, j)
        s6, s12 = self.terms(sigma2, r2)
        u = 4 * epsilon * (s12 - s6)
        if ti.static(self.shift_kind != "none"):
            c6, c12 = self.terms(sigma2, rc2)
            u -= 4 * epsilon * (c12 - c6)
            if ti.static(self.shift_kind == "force"):
                u += (ti.sqrt(r2) - ti.sqrt(rc2)) * self.magnitude_at_cutoff(epsilon, sigma2, rc2)
        if ti.static(self.mixture):
            u = u if r2 < rc2 else ti.zero(u)
        return u
