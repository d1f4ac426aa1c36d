"""Periodic boundaries: after each step, a particle that left a periodic box through one face
comes back through the opposite one,

    x_c ← x_c − L_c ⌊(x_c − lo_c) / L_c⌋        on each periodic axis c (L_c = hi_c − lo_c),

and its image counter n_c gains ⌊(x_c − lo_c) / L_c⌋, so x + n L is the unwrapped position
(its mean square displacement gives the diffusion constant). Spatial forces see the nearest
image of every pair (neighbours.py `image`). A box with no periodic axis needs no pass.
"""
import numpy as np
import taichi as ti

from ...registry import register_scene_part
from ..frozen import Frozen
from ..parts import Part, PartSpec


@register_scene_part(35)
@ti.data_oriented
class PeriodicWrap(Part):
    """Wraps positions into the [simulation] box on its periodic axes, counting images."""

    type_name = "periodic_box"
    keeps_forces = True
    writes = ("image",)

    @classmethod
    def from_scene(cls, model) -> list[PartSpec]:
        box = model.scene.simulation.box
        if box is None or not any(box.periodic):
            return []
        return [PartSpec(cls, box, {}, ("simulation", "box"))]

    @classmethod
    def make(cls, spec: PartSpec, making) -> "PeriodicWrap":
        return cls(spec.params, making.real, making.arena, making.n)

    def __init__(self, box, real, arena, n: int):
        self.size = tuple(box.size)
        self.edge = [Frozen(L, real) for L in box.size]
        self.corner = [Frozen(lo, real) for lo in box.lo]
        """L and lo per axis as constants of the scene's precision (a float literal would be float32)"""
        self.lo, self.size, self.periodic = tuple(box.lo), tuple(box.size), tuple(box.periodic)

    @ti.func
    def after_step(self, state, i, x, v, h):
        for c in ti.static(range(3)):
            if ti.static(self.periodic[c]):
                L = self.edge[c][None]
                k = ti.floor((x[c] - self.corner[c][None]) / L)
                if k != 0:
                    x[c] -= k * L
                    state.image[i][c] += ti.cast(k, ti.f32)  # (the record's image: whole numbers below 2^24)
        return x, v

    @staticmethod
    def unwrapped(x: np.ndarray, image: np.ndarray | None, size) -> np.ndarray:
        """Unwrapped positions x + n L [m] (float64) of wrapped positions x (..., 3) with image counts
        n (..., 3; None: none crossed) in a box of edges `size` (3,) [m]."""
        x = np.asarray(x, np.float64)
        return x if image is None else x + np.asarray(image, np.float64) * np.asarray(size, np.float64)
