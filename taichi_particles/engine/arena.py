"""One SNode tree per simulation, freed once the simulation is gone.

Taichi's CPU/CUDA backends allow at most 512 SNode trees per process (past
that the process crashes), and every batch of `ti.field` calls that a kernel
launch follows becomes one. So each Simulation creates all of its fields
through one `FieldArena` (a `ti.FieldsBuilder`) and finalises it once.

Destroying a tree makes Taichi drop *every* compiled kernel, so trees of
simulations that were garbage-collected are freed only at a safe moment: when
a new simulation is built (`reap`), and only once many have piled up.
"""
import contextlib
import gc
import weakref

import taichi as ti

REAP_ABOVE = 64  # live arenas before dead owners' trees are freed
_owned: list = []  # (weakref to owner, arena)


class WorldLayout:
    """K worlds of n particle slots each, world w's particle i at slot w·n + i (batch.py).

    `current` is the world whose particles a loop is being compiled for: the integrator's
    stage loop runs `for w in range(K): for slot in world w's slots`, and sets `current` to
    the Taichi expression w while its body is traced (`enter(w)` / `leave()`, compile time
    only), so a per-world parameter reads kd[w], invariant in the inner loop as a 0-d field is
    in a single world (the compiler then treats both alike: the same bits). Elsewhere
    `current` is None and the world is computed, w = slot // n."""

    def __init__(self, worlds: int = 1, size: int = 0):
        self.worlds, self.size = int(worlds), int(size)
        self.current = None

    @property
    def in_world_loop(self) -> bool:
        return self.current is not None

    def enter(self, w) -> None:
        self.current = w

    def leave(self) -> None:
        self.current = None


class FieldArena:
    def __init__(self, worlds: int = 1, world_size: int = 0):
        self.builder = ti.FieldsBuilder()
        self.tree = None
        self.layout = WorldLayout(worlds, world_size)
        """batched worlds (batch.py): K worlds of n slots; per-world parameters get shape (K,)"""

    def scalar(self, dtype, shape=()):
        """A scalar field; shape () (read as f[None]), n or (rows, cols)."""
        return self._place(ti.field(dtype), shape)

    def vector(self, n: int, dtype, shape=()):
        """A field of n-vectors; shape as for `scalar`."""
        return self._place(ti.Vector.field(n, dtype), shape)

    def matrix(self, rows: int, cols: int, dtype, shape=()):
        """A field of rows × cols matrices; shape as for `scalar`."""
        return self._place(ti.Matrix.field(rows, cols, dtype), shape)

    def _place(self, field, shape):
        if self.tree is not None:
            raise RuntimeError("FieldArena is finalised: create every field before the first use")
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        if not shape:
            self.builder.place(field)
        else:
            axes = ti.i if len(shape) == 1 else ti.ij
            self.builder.dense(axes, tuple(max(1, s) for s in shape)).place(field)
        return field

    def finalize(self) -> None:
        """Allocate the fields; after this they can be read, written and used in kernels."""
        if self.tree is None:
            self.tree = self.builder.finalize()

    @contextlib.contextmanager
    def building(self):
        """Create the fields inside; on an error the builder is finalised (an unfinalised one
        breaks every later field in the process) and its tree freed at the next `reap`."""
        try:
            yield self
        except BaseException:
            with contextlib.suppress(Exception):  # (nothing placed yet: nothing to free)
                self.finalize()
                _owned.append((lambda: None, self))
            raise

    def destroy(self) -> None:
        if self.tree is not None:
            self.tree.destroy()
            self.tree = None


def adopt(owner, arena: FieldArena) -> None:
    """Free `arena` with `owner`: at a later `reap` once the owner is garbage."""
    _owned.append((weakref.ref(owner), arena))


def reap() -> None:
    """Destroy the trees of collected owners, when more than REAP_ABOVE are held."""
    global _owned
    if len(_owned) <= REAP_ABOVE:
        return
    gc.collect()
    alive = []
    for ref, arena in _owned:
        if ref() is None:
            arena.destroy()
        elif arena.tree is not None:
            alive.append((ref, arena))
    _owned = alive
