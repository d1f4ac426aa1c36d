"""Damped springs between particle pairs (an n-ary force).

For a spring between a and b with l = x_a − x_b and Δv = v_a − v_b:

    f_a = −[k_s (|l| − r) + k_d (Δv·l)/|l|] l/|l|,    f_b = −f_a.

Each particle gathers the forces of its own springs from an adjacency list
(CSR: `offsets`, `other`, `spring`), so there are no atomic adds; the formula
is antisymmetric in a and b, so both ends compute exactly opposite forces.
"""

import numpy as np
import taichi as ti


@ti.data_oriented
class Springs:
    kind = "nary"

    def __init__(self, pairs: np.ndarray, ks: np.ndarray, kd: np.ndarray, rest: np.ndarray, n: int, real, arena):
        """pairs (S, 2) int; ks [N/m], kd [N·s/m], rest [m] each (S,); n particles."""
        self.count, self.n, self.real = len(pairs), n, real
        self.pairs = pairs
        self.initial = {"ks": ks, "kd": kd, "rest": rest}
        self.ks = arena.scalar(real, self.count)
        self.kd = arena.scalar(real, self.count)
        self.rest = arena.scalar(real, self.count)
        self.offsets = arena.scalar(ti.i32, n + 1)
        self.other = arena.scalar(ti.i32, 2 * self.count)
        self.spring = arena.scalar(ti.i32, 2 * self.count)

    def upload(self) -> None:
        """Write parameters and the adjacency list (after the arena is finalised)."""
        dtype = np.float64 if self.real == ti.f64 else np.float32
        for name, values in self.initial.items():
            getattr(self, name).from_numpy(values.astype(dtype))
        pairs = self.pairs
        ends = np.concatenate([pairs[:, 0], pairs[:, 1]])
        order = np.argsort(ends, kind="stable")
        self.offsets.from_numpy(np.searchsorted(ends[order], np.arange(self.n + 1)).astype(np.int32))
        self.other.from_numpy(np.concatenate([pairs[:, 1], pairs[:, 0]])[order].astype(np.int32))
        self.spring.from_numpy(np.tile(np.arange(self.count), 2)[order].astype(np.int32))

    @ti.func
    def force(self, i, x: ti.template(), v: ti.template()):
        """Total spring force [N] on particle i, from the position and velocity fields."""
        f = ti.Vector.zero(x.dtype, 3)
        for e in range(self.offsets[i], self.offsets[i + 1]):
            j, s = self.other[e], self.spring[e]
            l = x[i] - x[j]
            dv = v[i] - v[j]
            length = l.norm()
            if length > 0:
                direction = l / length
                f -= (self.ks[s] * (length - self.rest[s]) + self.kd[s] * dv.dot(direction)) * direction
        return f


def build_springs(scene, positions: np.ndarray, real, arena) -> Springs | None:
    """Concatenate the scene's spring sets; rest length defaults to the initial distance."""
    if not scene.springs:
        return None
    pairs, ks, kd, rest = [], [], [], []
    for spec in scene.springs:
        p = np.asarray(spec.pairs, dtype=np.int64).reshape(-1, 2)
        m = len(p)
        pairs.append(p)
        ks.append(np.broadcast_to(np.asarray(spec.ks, dtype=np.float64), (m,)))
        kd.append(np.broadcast_to(np.asarray(spec.kd, dtype=np.float64), (m,)))
        initial = np.linalg.norm(positions[p[:, 0]] - positions[p[:, 1]], axis=1)
        rest.append(initial if spec.rest_length is None else np.broadcast_to(np.asarray(spec.rest_length, dtype=np.float64), (m,)))
    return Springs(np.concatenate(pairs), np.concatenate(ks), np.concatenate(kd), np.concatenate(rest), len(positions), real, arena)
