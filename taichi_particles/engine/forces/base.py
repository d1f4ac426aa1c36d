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
scene's topology rather than a `[[forces]]` entry (the `[[springs]]` sets and the
meshes' springs) are scene parts (registry.SCENE_PARTS): `from_scene(model)`.
"""

import numpy as np
import taichi as ti

from ... import registry
from ...registry import FORCES
from ..params import Parametric, ParamsModel


class UnaryForce(Parametric):
    """A force on each particle from its own state. Subclasses define `Params`
    and `force(self, i, x, v, m)` returning the force vector [N]; a conservative one
    (f = −∇U) also sets `conservative = True` and gives `potential(self, i, x, v, m)`,
    its potential energy U [J] (energy.py sums it; the others are reported as having none)."""

    kind = "unary"
    conservative = False
    """whether `potential` is defined (f = −∇U); False: drag, wind, fields, buoyancy"""
    position_only = False
    """whether the force reads positions alone (gravity): velocity Verlet can then reuse the
    end-of-step forces as the next step's (integrators/verlet.py)"""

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
    """A force that couples particles. Subclasses define `accumulate(self, state)`: a @ti.func
    with its own loop(s) over `range(state.n)` that adds each particle's force [N] into
    `state.f[i]`, skipping slots where `state.is_alive(i)` is false. Every other member below
    is optional, declared here with its default; the system and the implicit solver use only
    what a force overrides (`offers`)."""

    kind = "nary"
    conservative = False
    """whether `potential` is defined (f = −∇U)"""
    position_only = False
    """whether the force reads positions alone (spatial forces; not damped springs)"""
    writes = ("f",)
    Params = ParamsModel
    by_world = False
    """whether its passes can run one batched world at a time (batch.py: they never cross worlds)"""
    spring_count: int | None = None
    """pairs it walks each pass, for the step's cost estimate (system.py); None: a per-particle force"""
    pair_count: int | None = None
    """a spatial force's pair visits per pass (each particle gathers its own: no atomics), for the cost estimate"""

    @classmethod
    def cutoff(cls, params) -> float | None:
        """A spatial force's cutoff rc [m] for these parameters (forces/spatial.py): the scene then
        gets the shared neighbour search (neighbours.py); None: not a spatial force."""
        return None

    @ti.func
    def accumulate(self, state):
        """Add every living particle's force [N] into state.f."""
        raise NotImplementedError

    # -- split in two: the force never goes through state.f (springs) ---------------------------
    @ti.func
    def precompute(self, state):
        """A @ti.func with its own loops that leaves per-particle results in the force's own fields;
        the system calls it where it would call `accumulate`."""

    @ti.func
    def gather(self, state, i):
        """Particle i's force [N] from what `precompute` left, summed inside the system's
        per-particle loop; offered together with `precompute`."""
        return ti.Vector.zero(state.real, 3)

    # -- the serial path's sweep: computed inside the particle loop, slot by slot ---------------
    def prepare_sweep(self, arena) -> None:
        """Make the fields a sweep needs (before the arena is finalised), when the system sweeps."""

    @ti.func
    def sweep(self, state, i, x, v, x4: ti.template(), v4: ti.template()):
        """Particle i's force [N] as (x, y, z, 0) at its turn in a loop over the slots in order
        (x, v: its 4-lane state; x4, v4: every particle's), for one-stage methods on the serial path."""
        return ti.Vector.zero(state.real, 4)

    @ti.func
    def clear_pending(self, i):
        """Before a serial launch's sweeps: forget what earlier sweeps left for particle i."""

    # -- implicit solvers ----------------------------------------------------------------------
    @ti.func
    def apply_jacobian(self, state, u: ti.template(), out: ti.template(), a, b):
        """out[i] += a·(∂f/∂x u)[i] + b·(∂f/∂v u)[i] for a field u of 3-vectors (the products an
        implicit linear solve needs). Without it, implicit Euler treats the force explicitly."""

    @ti.func
    def jacobian_diagonal(self, state, out: ti.template(), a, b):
        """out[i] += the diagonal of a·∂f_i/∂x_i + b·∂f_i/∂v_i (a Jacobi preconditioner's share)."""

    # precomputed 3×3 blocks of the Newton step's matrix, once per step (springs.py describes
    # them): implicit Euler's fast "blocks" formulation and its Gauss–Seidel and multigrid
    # preconditioners need a force to offer all of these; one that gives only `apply_jacobian`
    # makes the solve use the "walk" products (integrators/implicit_euler.py says which in the run summary)
    def make_blocks(self, arena) -> None:
        """Make the per-pair block fields (before the arena is finalised)."""

    @ti.func
    def prepare_blocks(self, state, h, u: ti.template()):
        """At x now: every pair's block of A = M − h ∂f/∂v − h² ∂f/∂x, and ∂f/∂x u (read by `gather`)."""

    @ti.func
    def block_walk(self, state, u: ti.template()):
        """The parallel path's product with the blocks (read by `block_gather`)."""

    @ti.func
    def block_gather(self, i):
        """Particle i's share of the last `block_walk`."""
        return ti.Vector.zero(self.real, 3)

    @ti.func
    def block_sweep(self, j, pj, p: ti.template(), q: ti.template()):
        """The serial path's product at particle j's turn: (j's share, the pairs' part of p·Ap)."""
        return ti.Vector.zero(self.real, 4), ti.cast(0, self.real)

    @ti.func
    def lower_sum(self, i, u: ti.template()):
        """Σ K u_j over particle i's pairs to lower slots (a forward Gauss–Seidel sweep)."""
        return ti.Vector.zero(self.real, 4)

    @ti.func
    def upper_sum(self, i, u: ti.template()):
        """Σ K u_j over particle i's pairs to higher slots (a backward Gauss–Seidel sweep)."""
        return ti.Vector.zero(self.real, 4)

    @ti.func
    def block_diagonal(self, i):
        """Σ of particle i's blocks, a 3×3 matrix (its share of A's diagonal block)."""
        return ti.Matrix.zero(self.real, 3, 3)

    # -- energy --------------------------------------------------------------------------------
    @ti.func
    def potential(self, state, total: ti.template(), k):
        """Add its potential energy U [J] into total[k] (a reduction with its own loop); only when
        `conservative` (springs: U = ½ k_s (|x_a − x_b| − L)², see energy.py)."""

    @property
    def gathers(self) -> bool:
        """Whether it is split into `precompute` and a per-particle `gather`."""
        return self.offers("gather")

    @property
    def sweeps(self) -> bool:
        """Whether it can be computed in a serial sweep."""
        return self.offers("sweep")


def register_force(name: str):
    """Class decorator: make `cls`, a UnaryForce or NaryForce subclass, usable as
    `[[forces]] type = name` (registry.py keeps the table)."""
    return registry.checked(registry.register_force(name), f'@register_force("{name}")', (UnaryForce, NaryForce),
                            "a force: derive it from UnaryForce or NaryForce")


def grouped(keys, n: int):
    """The CSR grouping n-ary forces gather by: items with keys (K,) in [0, n) sorted stably
    by key, `order` (K,), and `offsets` (n + 1,): key i's items are order[offsets[i]:offsets[i + 1]]."""
    order = np.argsort(keys, kind="stable")
    return order, np.searchsorted(keys[order], np.arange(n + 1))


__all__ = ["FORCES", "register_force", "UnaryForce", "NaryForce", "ParamsModel"]
