"""Which blocks of slots can hold a living particle, so that a step skips the others.

An emitter's pool is a ring filled in cursor order: at 50% occupancy with lifespans
of 1.5–2.5 s and a 4 s lap, the arc the cursor is about to refill (37.5% of the
slots) is dead as a whole. The slots are cut into blocks of BLOCK; `live[b]` is an
upper bound on the living slots of block b:

- a birth adds 1 to its block (the emitter's plan, when it takes a slot);
- the step's last stage counts the survivors of every block it visits and stores
  that count (deaths by aging or by a collision rule happen inside that loop);
- anything written from the host (`State.load`, a reset) marks every block as
  possibly living (BLOCK), and the next step counts them.

A block whose bound is 0 holds no living particle, so skipping it is always correct
(drop_new and kill_oldest may leave living slots scattered: their blocks are
visited). Inside a visited block each slot is still tested for `alive`.
"""
import math

import taichi as ti

BLOCK = 256
"""slots per block: 256 slots are 3 KiB of float32 positions, long enough runs for the
prefetcher, fine enough to skip most of a dead arc"""


def spread_stride(blocks: int) -> int:
    """A step S coprime with `blocks`, about blocks / φ: visiting blocks (o · S) mod blocks
    for o = 0, 1, ... spreads any run of consecutive o evenly over the pool. Taichi's CPU
    loop gives each thread a contiguous run of o, and the dead arc is contiguous: without
    the spread one thread could get most of the dead blocks and wait for the other."""
    stride = max(1, round(blocks / ((1 + math.sqrt(5)) / 2)))
    while math.gcd(stride, blocks) != 1:
        stride += 1
    return stride


@ti.data_oriented
class Occupancy:
    """Per block of BLOCK slots, an upper bound on its living slots (`live`, i32)."""

    def __init__(self, arena, n: int):
        self.n = n
        self.blocks = max(1, math.ceil(n / BLOCK))
        self.stride = spread_stride(self.blocks)
        self.live = arena.scalar(ti.i32, self.blocks)
        """upper bound on the living slots of each block; exact after a step's last stage"""

    def reset(self) -> None:
        """After the host writes `alive`: every block may hold living slots (the next step counts)."""
        self.live.fill(BLOCK)

    @ti.func
    def born(self, i):
        """Slot i is taken for a birth."""
        self.live[i // BLOCK] += 1

    @ti.func
    def block(self, o):
        """The o-th block to visit: (o · stride) mod blocks (a permutation)."""
        return ti.cast((ti.cast(o, ti.i64) * self.stride) % self.blocks, ti.i32)

    @ti.func
    def first(self, b):
        return b * BLOCK

    @ti.func
    def end(self, b):
        """One past the last slot of block b."""
        return ti.min((b + 1) * BLOCK, self.n)
