"""Spatial forces: pair forces between nearby particles, on the shared neighbour search.

A spatial force gives its cutoff rc and one pair rule; the base does the rest:

    f_i = Σ_{j ≠ i, r_ij < rc} pair_force(i, j, d_ij, r²_ij)     d_ij = x_i − x_j (nearest image) [m]
    U   = ½ Σ_i Σ_{j ≠ i, r_ij < rc} pair_potential(i, j, r²_ij)  (each pair once)

Each particle sums its own pairs (a gather from its neighbour list, neighbours.py): no atomic
adds, the same sum in the same order on every run. When pair_force(i, j) = −pair_force(j, i),
as for every central force, momentum is conserved to round-off.

To add one: a module here with a `SpatialForce` subclass that defines `Params` (with a
cutoff), `cutoff(params)`, `pair_force` and `pair_potential` (@ti.func), decorated with
`@register_force("name")`, and one import line in forces/__init__.py (lennard_jones.py is the model).
"""
import math

import taichi as ti

from ..frozen import Frozen
from ..neighbours import NeighbourGrid
from .base import NaryForce


@ti.data_oriented
class SpatialForce(NaryForce):
    """A pair force within a cutoff, summed over the neighbour search's pairs (module docstring)."""

    conservative = True
    position_only = True

    @classmethod
    def cutoff(cls, params) -> float:
        """rc [m]; math.inf: every pair (an open system's Coulomb or gravity)."""
        raise NotImplementedError

    def link(self, parts: list) -> None:
        self.grid = next(part for part in parts if isinstance(part, NeighbourGrid))
        self.rc = float(type(self).cutoff(self.params))
        """the cutoff [m], compiled in (changing it changes the lists' reach: not a tunable)"""
        self.every_pair = not math.isfinite(self.rc)
        """no cutoff (coulomb and gravitation over all pairs): every pair is summed, no list is read"""
        finite = self.rc if not self.every_pair else 0.0
        self.rc_value, self.rc2 = Frozen(finite, self.real), Frozen(finite**2, self.real)
        """rc [m] and rc² [m²] as constants of the scene's precision"""
        n = self.grid.n
        self.pair_count = n * n if self.grid.all_pairs or self.every_pair else int(n * self.grid.capacity / 1.6)
        """pair visits per pass (each particle sums its own pairs), for the step's cost estimate"""

    def set(self, name: str, value, world: int | None = None) -> None:
        """As Parametric.set, refusing a value that would change the cutoff the lists are built for."""
        data = {**self.params.model_dump(), name: value}
        changed = type(self).cutoff(type(self.params).model_validate(data))
        if changed != self.rc:
            raise ValueError(f"{name}: {value!r} changes the cutoff from {self.rc:g} to {changed:g} m; the neighbour "
                             "lists are built for the cutoff: make a new Simulation instead")
        super().set(name, value, world)

    @ti.func
    def pair_force(self, i, j, d, r2):
        """The force [N] on particle i from j at d = x_i − x_j, r2 = |d|² < rc²."""
        raise NotImplementedError

    @ti.func
    def pair_potential(self, i, j, r2):
        """The pair's potential energy U(r) [J] at r2 = r² < rc²."""
        raise NotImplementedError

    @ti.func
    def counts(self, r2):
        """Whether a pair at r² = r2 interacts: within the cutoff, and apart (two particles at one
        point have no direction between them: they exert nothing, as central_gravity at its centre)."""
        inside = r2 > 0
        if ti.static(not self.every_pair):
            inside = inside and r2 < self.rc2[None]
        return inside

    @ti.func
    def force_within(self, f, i, j, d, r2):
        """f plus j's force on i if j is within the cutoff."""
        if self.counts(r2):
            f += self.pair_force(i, j, d, r2)
        return f

    @ti.func
    def energy_within(self, u, i, j, d, r2):
        """u plus the pair's energy (f64) if j is within the cutoff."""
        if self.counts(r2):
            u += ti.cast(self.pair_potential(i, j, r2), ti.f64)
        return u

    @ti.func
    def accumulate(self, state):
        for i in range(state.n):
            if state.is_alive(i):
                state.f[i] += self.grid.sum_pairs(self.force_within, state, i, ti.Vector.zero(state.real, 3),
                                                  self.every_pair)

    @ti.func
    def potential(self, state, total: ti.template(), k):
        """U = ½ Σ_i Σ_j U(r_ij) [J], summed in float64."""
        self.grid.update(state)  # the lists at the positions measured
        for i in range(state.n):
            if state.is_alive(i):
                pairs = self.grid.sum_pairs(self.energy_within, state, i, ti.cast(0, ti.f64), self.every_pair)
                total[k] += 0.5 * pairs + self.self_energy(state, i)

    @ti.func
    def virial_within(self, w, i, j, d, r2):
        """w plus d · (j's force on i) [J] (f64) if j is within the cutoff."""
        if self.counts(r2):
            w += ti.cast(d.dot(self.pair_force(i, j, d, r2)), ti.f64)
        return w

    @ti.func
    def virial(self, state, total: ti.template(), k):
        """total[k] += W = Σ_{i<j} d_ij · f_ij [J] (f64), the pair virial of the pressure
        P = (Σ m |v|² + W) / (3V)."""
        self.grid.update(state)
        for i in range(state.n):
            if state.is_alive(i):
                total[k] += 0.5 * self.grid.sum_pairs(self.virial_within, state, i, ti.cast(0, ti.f64), self.every_pair)

    @ti.func
    def self_energy(self, state, i):
        """A per-particle term of U [J] besides the pairs (the damped shifted Coulomb sum's), f64."""
        return ti.cast(0, ti.f64)
