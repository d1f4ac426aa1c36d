"""Strain limiting for cloth (Provot 1995, "Deformation constraints in a mass-spring
model to describe rigid cloth behavior", Graphics Interface): a post-step pass.

After each step, every structural and shear edge (a, b) of a cloth with
`max_stretch = τ` that is longer than τ·r (r its rest length) is shortened to τ·r
by moving its ends towards each other along d = (x_b − x_a)/L:

    Δx_a = s_a (L − τ r) d,    Δx_b = −s_b (L − τ r) d,

with s = ½ for two free ends, s = 1 for the free end of an edge whose other end is
pinned, and 0 for a pinned end (Provot's rule). Edges share particles, so the
corrections are applied as Jacobi iterations: each iteration every particle gathers
the corrections of its own edges from an adjacency list (CSR, no atomic adds, the
same result on every run and thread count) and takes their mean, which cannot
overshoot when several edges pull the same way (constraint averaging, as in
position-based dynamics). Velocities follow the positions, v += Δx/h, as if the
step had ended where the limit puts the particle.
"""
from __future__ import annotations

import numpy as np
import taichi as ti

from ...registry import register_scene_part
from ..parts import Part, PartSpec
from ..record import numpy_dtype

ITERATIONS = 8
"""Jacobi iterations per step (compiled in, unrolled; what 4, 8 and 16 leave of the excess:
docs/bench/notes.md)"""


@register_scene_part(20)
@ti.data_oriented
class StrainLimit(Part):
    """All limited edges of a scene's cloths; max lengths τ·r and shares in fields."""

    writes = ("x", "v")

    def __init__(self, pairs: np.ndarray, max_length: np.ndarray, pinned: np.ndarray, real, arena,
                 iterations: int = ITERATIONS):
        """pairs (E, 2) global indices; max_length (E,) τ·rest [m]; pinned (n,) bool."""
        self.real, self.iterations = real, int(iterations)
        self.pairs, self.max_length_values, self.pinned = pairs, max_length, pinned
        self.members_values = np.unique(pairs)
        m, e = len(self.members_values), len(pairs)
        self.m = m
        self.members = arena.scalar(ti.i32, m)
        """particles with limited edges, (M,)"""
        self.offsets = arena.scalar(ti.i32, m + 1)
        """CSR row starts into other/max_length/share, per member, (M + 1,)"""
        self.other = arena.scalar(ti.i32, 2 * e)
        self.max_length = arena.scalar(real, 2 * e)
        """τ·rest [m] per adjacency entry, (2E,)"""
        self.share = arena.scalar(real, 2 * e)
        """fraction s of the excess length this end moves, (2E,)"""
        self.dx = arena.vector(3, real, m)
        """this iteration's correction [m] per member, (M, 3)"""

    @classmethod
    def from_scene(cls, model) -> list[PartSpec]:
        """The pass for the scene's cloths with max_stretch, if any has one."""
        pairs, limits = [], []
        for part in model.meshes:
            if part.key == "cloth" and part.spec.max_stretch is not None:
                pairs.append(part.arrays["limit_pairs"] + part.offset)
                limits.append(part.spec.max_stretch * part.arrays["limit_rest"])
        if not pairs:
            return []
        return [PartSpec(cls, data={"pairs": np.concatenate(pairs), "max_length": np.concatenate(limits),
                                    "pinned": model.initial["pinned"]}, where=("cloth",))]

    @classmethod
    def make(cls, spec: PartSpec, making) -> "StrainLimit":
        d = spec.data
        return cls(d["pairs"], d["max_length"], d["pinned"], making.real, making.arena)

    def upload(self) -> None:
        """Members, the adjacency list sorted by member, and each entry's max length and share."""
        pairs = self.pairs
        ends = np.concatenate([pairs[:, 0], pairs[:, 1]])
        others = np.concatenate([pairs[:, 1], pairs[:, 0]])
        order = np.argsort(ends, kind="stable")
        ends, others = ends[order], others[order]
        free_self, free_other = ~self.pinned[ends], ~self.pinned[others]
        share = np.where(free_self, np.where(free_other, 0.5, 1.0), 0.0)
        dtype = numpy_dtype(self.real)
        self.members.from_numpy(self.members_values.astype(np.int32))
        self.offsets.from_numpy(np.append(np.searchsorted(ends, self.members_values), len(ends)).astype(np.int32))
        self.other.from_numpy(others.astype(np.int32))
        self.max_length.from_numpy(np.tile(self.max_length_values, 2)[order].astype(dtype))
        self.share.from_numpy(share.astype(dtype))

    @ti.func
    def post_step(self, system, step, h):
        s = system.state
        for _ in ti.static(range(self.iterations)):
            for k in range(self.m):
                i = self.members[k]
                total = ti.Vector.zero(s.real, 3)
                active = 0
                for e in range(self.offsets[k], self.offsets[k + 1]):
                    j = self.other[e]
                    if s.is_alive(j):
                        l = s.x[j] - s.x[i]
                        length = l.norm()
                        excess = length - self.max_length[e]
                        if excess > 0:
                            total += self.share[e] * excess / length * l
                            active += 1
                self.dx[k] = total / ti.max(active, 1)
            for k in range(self.m):
                i = self.members[k]  # each particle once: plain stores (`+=` through an index is an atomic)
                s.x[i] = s.x[i] + self.dx[k]
                s.v[i] = s.v[i] + self.dx[k] / h
