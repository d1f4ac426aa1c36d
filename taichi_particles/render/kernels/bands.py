"""Band lists for splats without atomics (CPU): the rows of a grid (the visibility buffer's
sample rows, the shadow map's texel rows) are cut into bands of BAND_ROWS rows, and each item
(a ball, a ball's shadow) is listed in every band its rows reach, by a counting sort over
CHUNKS chunks of items, one task per chunk (count, prefix sum, fill: no atomics). A kernel
over the bands then draws each band's items into that band's rows only: a band belongs to one
thread, so a depth test or a sum is a plain read and store instead of an atomic (a locked
compare-and-swap loop on x86: the largest single cost of the atomic splats), and the band's
rows stay in cache while its items are drawn. Within a band the items come in their own
order, so the result does not depend on the threads.

The loops over chunks and bands hand out one iteration per task (``block_dim=1``), which
Taichi's CPU backend honours only for kernels compiled under ``runtime.TASK_LOOP_CONFIG``:
every call goes through ``runtime.task_per_iteration``. (Compiled with Taichi's defaults, a
loop of fewer than ~1,000 iterations runs on one thread.)

The lists pay while the items' data stay in cache: each band reads its items' data through
the lists, scattered over the item arrays; hence MAX_BANDED."""
import taichi as ti

from ...runtime import task_per_iteration
from .common import Buffers, nd_i32, nd_ivec2

BAND_ROWS = 32
"""sample rows per band"""
MAX_BANDED = 200_000
"""a draw call of more items uses the atomic splat (see module): at 1M bench balls the banded
opaque splat cost 1.2x the atomic one's CPU time"""
CHUNKS = 64
"""the balls are counted and listed in this many chunks, one task each (no atomics)"""


@ti.kernel
def count_bands(n: ti.i32, spans: nd_ivec2, counts: ti.template(), start: ti.template()) -> ti.i32:
    """counts[c, b] = how many items of chunk c (of CHUNKS: items k in [c·n/CHUNKS, (c + 1)·n/CHUNKS))
    have rows in band b (spans[k] = (first row, last row); first > last: none), each chunk counted
    by one task (no atomics); then, serially, counts[c, b] becomes where chunk c's entries of band b
    start, bands in order and chunks in order within a band, and start[b] where band b's do;
    returns the entries in all."""
    ti.loop_config(block_dim=1)
    for c in range(CHUNKS):
        for b in range(counts.shape[1]):
            counts[c, b] = 0
        for k in range(c * n // CHUNKS, (c + 1) * n // CHUNKS):
            for b in range(spans[k][0] // BAND_ROWS, spans[k][1] // BAND_ROWS + 1):
                counts[c, b] += 1
    ti.loop_config(serialize=True)
    for _ in range(1):
        acc = 0
        for b in range(counts.shape[1]):
            start[b] = acc
            for c in range(CHUNKS):
                m = counts[c, b]
                counts[c, b] = acc
                acc += m
        start[counts.shape[1]] = acc
    return start[counts.shape[1]]


@ti.kernel
def fill_bands(n: ti.i32, spans: nd_ivec2, cursor: ti.template(), items: nd_i32):
    """items[start[b] .. start[b + 1]) lists the items k whose rows reach band b, in order of k;
    cursor: count_bands' counts (each chunk's next entry per band), chunk by chunk as there."""
    ti.loop_config(block_dim=1)
    for c in range(CHUNKS):
        for k in range(c * n // CHUNKS, (c + 1) * n // CHUNKS):
            for b in range(spans[k][0] // BAND_ROWS, spans[k][1] // BAND_ROWS + 1):
                items[cursor[c, b]] = k
                cursor[c, b] += 1


class Bands:
    """Band lists over `rows` rows: per chunk and band counts (then cursors), band starts
    (fields), the items' row spans and the items (ti.ndarrays that grow by doubling). Use:
    fill `spans(n)` with each item's (first row, last row) (first > last: none, rows in
    [0, rows)), `list(n)`, then a kernel over the bands reads `start` and `items` (each band's
    items in order): call it inside ``runtime.task_per_iteration``."""

    def __init__(self, rows: int):
        self.rows = rows
        nb = -(-rows // BAND_ROWS)
        self.counts = ti.field(ti.i32, (CHUNKS, nb))
        self.start = ti.field(ti.i32, nb + 1)
        self._spans = Buffers(span=ti.math.ivec2)
        self._items = Buffers(k=ti.i32)

    def spans(self, n: int):
        """The (n,) ivec2 ndarray (at least) to fill with the row spans of items 0 .. n − 1."""
        self._spans.count = 0
        self._spans.reserve(max(n, 1))
        return self._spans.span

    @property
    def items(self):
        return self._items.k

    def list(self, n: int) -> None:
        """List items 0 .. n − 1 per band, from their spans."""
        with task_per_iteration():
            total = count_bands(n, self._spans.span, self.counts, self.start)
            self._items.count = 0
            self._items.reserve(max(total, 1))
            fill_bands(n, self._spans.span, self.counts, self._items.k)
