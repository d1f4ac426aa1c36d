"""Force objects (Witkin & Baraff): each adds into the particle's force accumulator.

Kinds, which decide where the system evaluates them:
- "unary" (`UnaryForce`): depends only on the particle's own state (gravity,
  drag, wind). Its `force` is inlined into the integrator's per-particle loop,
  so a scene with only unary forces runs one fused loop per stage.
- "nary" (`NaryForce`): couples particles (springs, a pull to the centre of
  mass, later bending and triangle forces). Each has its own pass,
  `accumulate(state)`, that adds into the accumulator field `state.f` before
  the per-particle loop, and may give `apply_jacobian` for implicit solvers.

Both kinds are registered the same way, `@register_force("name")`, and are
then usable as `[[forces]] type = "name"`. N-ary forces whose data is the
scene's topology rather than a `[[forces]]` entry (the `[[springs]]` sets)
build themselves in `from_scene`, listed in `forces.SCENE_FORCES`.
"""

import numpy as np
import taichi as ti

from ...registry import FORCES, register_force
from ..params import Parametric, ParamsModel


class UnaryForce(Parametric):
    """A force on each particle from its own state. Subclasses define `Params`
    and `force(self, i, x, v, m)` returning the force vector [N]; a conservative one
    (f = −∇U) also sets `conservative = True` and gives `potential(self, i, x, v, m)`,
    its potential energy U [J] (energy.py sums it; the others are reported as having none)."""

    kind = "unary"
    conservative = False
    """whether `potential` is defined (f = −∇U); False: drag, wind, fields, buoyancy"""

    @classmethod
    def damping_rate(cls, params) -> float:
        """Linear damping coefficient c [N·s/m] in f = −c v, if the force has one (for stability)."""
        return 0.0

    @ti.func
    def force(self, i, x, v, m):
        raise NotImplementedError

    @ti.func
    def damping(self, i, m):
        """c [N·s/m] in ∂f/∂v = −c I, for implicit solvers; 0: the force does not depend on v."""
        return 0.0

    @ti.func
    def potential(self, i, x, v, m):
        """Potential energy U [J] of particle i (mass m [kg]) at x [m]; only when `conservative`."""
        raise NotImplementedError


class NaryForce(Parametric):
    """A force that couples particles. Subclasses define `accumulate(self, state)`:
    a @ti.func with its own loop(s) over `range(state.n)` that adds each particle's
    force [N] into `state.f[i]`, skipping slots where `state.is_alive(i)` is false.

    Optionally `apply_jacobian(self, state, u, out, a, b)`: out[i] += a·(∂f/∂x u)[i]
    + b·(∂f/∂v u)[i] for a field u of 3-vectors (what implicit Euler's linear solve needs),
    and `jacobian_diagonal(self, state, out, a, b)`: out[i] += the diagonal of
    a·∂f_i/∂x_i + b·∂f_i/∂v_i (its preconditioner).

    Optionally split in two (springs do): `precompute(self, state)`, a @ti.func with its own
    loops that leaves per-particle results in the force's own fields, and `gather(self,
    state, i)` returning particle i's force [N] from them. The system then calls `precompute`
    where it would call `accumulate`, and adds `gather(i)` inside its per-particle loop,
    so the force never goes through `state.f`.

    A conservative one sets `conservative = True` and gives `potential(self, state, total, k)`:
    a @ti.func with its own loop that adds its potential energy U [J] into `total[k]`
    (a reduction; springs: U = ½ k_s (|x_a − x_b| − L)², see energy.py)."""

    kind = "nary"
    conservative = False
    writes = ("f",)
    Params = ParamsModel
    apply_jacobian = None
    jacobian_diagonal = None
    gather = None

    @classmethod
    def from_scene(cls, scene, initial: dict, real, arena) -> "NaryForce | None":
        """An instance built from the scene's topology (e.g. its [[springs]]), or None."""
        return None

    def topology(self) -> dict:
        """Index arrays the trajectory records and the renderer draws, e.g. {"springs": (S, 2)}."""
        return {}

    @ti.func
    def accumulate(self, state):
        raise NotImplementedError


def grouped(keys, n: int):
    """The CSR grouping n-ary forces gather by: items with keys (K,) in [0, n) sorted stably
    by key, `order` (K,), and `offsets` (n + 1,): key i's items are order[offsets[i]:offsets[i + 1]]."""
    order = np.argsort(keys, kind="stable")
    return order, np.searchsorted(keys[order], np.arange(n + 1))


__all__ = ["FORCES", "register_force", "UnaryForce", "NaryForce", "ParamsModel"]
