"""Damped springs between particle pairs: the first n-ary force.

For a spring between a and b with l = x_a − x_b, L = |l|, d = l/L, Δv = v_a − v_b
and rest length r:

    f_a = −[k_s (L − r) + k_d (Δv·d)] d,    f_b = −f_a.

Each particle gathers the forces of its own springs from an adjacency list
(CSR: `offsets`, `other`, `spring`), so there are no atomic adds; the formula
is antisymmetric in a and b, so both ends compute exactly opposite forces.

Jacobians (Baraff & Witkin 1998), for implicit solvers, per spring and end a:

    ∂f_a/∂x_a = −k_s [d dᵀ + (1 − r/L)(I − d dᵀ)],    ∂f_a/∂v_a = −k_d d dᵀ,

with ∂f_a/∂x_b = −∂f_a/∂x_a (likewise for v). The damping term's dependence on
x is left out, as in Baraff & Witkin, which keeps the matrices symmetric.
"""

import numpy as np
import taichi as ti

from ..params import ParamsModel
from ..record import numpy_dtype
from .base import NaryForce


def spring_arrays(scene, x: np.ndarray) -> dict[str, np.ndarray]:
    """The scene's [[springs]] sets concatenated, then the springs of its cloths, ropes and
    soft bodies (global indices, scene.meshes.mesh_parts order): pairs (S, 2) int64,
    ks [N/m], kd [N·s/m], rest [m] (S,) float64; a [[springs]] rest length defaults to the
    distance at the initial positions x (n, 3), a mesh's is its builder's."""
    from ..scene.meshes import mesh_parts

    pairs, ks, kd, rest = [np.zeros((0, 2), np.int64)], [np.zeros(0)], [np.zeros(0)], [np.zeros(0)]
    for spec in scene.springs:
        p = np.asarray(spec.pairs, dtype=np.int64).reshape(-1, 2)
        per = lambda value: np.broadcast_to(np.asarray(value, dtype=np.float64), (len(p),))  # noqa: E731
        pairs.append(p)
        ks.append(per(spec.ks))
        kd.append(per(spec.kd))
        initial = np.linalg.norm(x[p[:, 0]] - x[p[:, 1]], axis=1)
        rest.append(initial if spec.rest_length is None else per(spec.rest_length))
    for mesh in mesh_parts(scene):
        a = mesh.arrays
        pairs.append(a["pairs"] + mesh.offset)
        ks.append(a["ks"])
        kd.append(a["kd"])
        rest.append(a["rest"])
    return {"pairs": np.concatenate(pairs), "ks": np.concatenate(ks), "kd": np.concatenate(kd),
            "rest": np.concatenate(rest)}


@ti.data_oriented
class Springs(NaryForce):
    """All of a scene's springs; per-spring ks, kd and rest length live in fields."""

    type_name = "springs"

    def __init__(self, pairs: np.ndarray, ks: np.ndarray, kd: np.ndarray, rest: np.ndarray, n: int, real, arena):
        """pairs (S, 2) int; ks [N/m], kd [N·s/m], rest [m] each (S,); n particle slots."""
        super().__init__(ParamsModel(), real, arena)
        self.count, self.n, self.real = len(pairs), n, real
        self.pairs = pairs
        self.initial = {"ks": ks, "kd": kd, "rest": rest}
        self.ks = arena.scalar(real, self.count)
        self.kd = arena.scalar(real, self.count)
        self.rest = arena.scalar(real, self.count)
        self.offsets = arena.scalar(ti.i32, n + 1)
        self.other = arena.scalar(ti.i32, 2 * self.count)
        self.spring = arena.scalar(ti.i32, 2 * self.count)

    @classmethod
    def from_scene(cls, scene, initial: dict, real, arena) -> "Springs | None":
        a = spring_arrays(scene, initial["x"])  # [[springs]] and the meshes' springs
        if not scene.springs and not len(a["pairs"]):
            return None
        return cls(a["pairs"], a["ks"], a["kd"], a["rest"], len(initial["x"]), real, arena)

    def topology(self) -> dict:
        return {"springs": self.pairs}

    def arrays(self) -> dict[str, np.ndarray]:
        """The live parameters as float64 numpy: pairs, ks, kd, rest (as `spring_arrays`)."""
        out = {name: getattr(self, name).to_numpy().astype(np.float64) for name in ("ks", "kd", "rest")}
        out["pairs"] = self.pairs
        return out

    def upload(self) -> None:
        """Write parameters and the adjacency list (after the arena is finalised)."""
        dtype = numpy_dtype(self.real)
        for name, values in self.initial.items():
            getattr(self, name).from_numpy(values.astype(dtype))
        pairs = self.pairs
        ends = np.concatenate([pairs[:, 0], pairs[:, 1]])
        order = np.argsort(ends, kind="stable")
        self.offsets.from_numpy(np.searchsorted(ends[order], np.arange(self.n + 1)).astype(np.int32))
        self.other.from_numpy(np.concatenate([pairs[:, 1], pairs[:, 0]])[order].astype(np.int32))
        self.spring.from_numpy(np.tile(np.arange(self.count), 2)[order].astype(np.int32))

    @ti.func
    def accumulate(self, state):
        for i in range(state.n):
            if state.is_alive(i):
                state.f[i] += self.force_on(state, i)

    @ti.func
    def force_on(self, state, i):
        """Total spring force [N] on particle i (springs to dead slots are inactive)."""
        x, v = ti.static(state.x, state.v)
        f = ti.Vector.zero(state.real, 3)
        for e in range(self.offsets[i], self.offsets[i + 1]):
            j, s = self.other[e], self.spring[e]
            if state.is_alive(j):
                l = x[i] - x[j]
                dv = v[i] - v[j]
                length = l.norm()
                if length > 0:
                    d = l / length
                    f -= (self.ks[s] * (length - self.rest[s]) + self.kd[s] * dv.dot(d)) * d
        return f

    @ti.func
    def apply_jacobian(self, state, u: ti.template(), out: ti.template(), a, b):
        """out[i] += a·(∂f/∂x u)[i] + b·(∂f/∂v u)[i] for every living particle i."""
        x = ti.static(state.x)
        for i in range(state.n):
            if state.is_alive(i):
                total = ti.Vector.zero(state.real, 3)
                for e in range(self.offsets[i], self.offsets[i + 1]):
                    j, s = self.other[e], self.spring[e]
                    if state.is_alive(j):
                        l = x[i] - x[j]
                        length = l.norm()
                        if length > 0:
                            d = l / length
                            du = u[i] - u[j]
                            along = d.dot(du) * d
                            stretch = 1 - self.rest[s] / length
                            kx = -self.ks[s] * (along + stretch * (du - along))
                            kv = -self.kd[s] * along
                            total += a * kx + b * kv
                out[i] += total

    @ti.func
    def jacobian_diagonal(self, state, out: ti.template(), a, b):
        """out[i] += the diagonal of a·∂f_i/∂x_i + b·∂f_i/∂v_i (for a Jacobi preconditioner)."""
        x = ti.static(state.x)
        for i in range(state.n):
            if state.is_alive(i):
                total = ti.Vector.zero(state.real, 3)
                for e in range(self.offsets[i], self.offsets[i + 1]):
                    j, s = self.other[e], self.spring[e]
                    if state.is_alive(j):
                        l = x[i] - x[j]
                        length = l.norm()
                        if length > 0:
                            d2 = (l / length) ** 2
                            stretch = 1 - self.rest[s] / length
                            total += -a * self.ks[s] * (d2 + stretch * (1 - d2)) - b * self.kd[s] * d2
                out[i] += total
