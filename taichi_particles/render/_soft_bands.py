"""Banded splat of opaque balls (CPU, PACKED visibility): the sample rows are cut into bands
of BAND_ROWS rows; each ball is listed in every band its rows reach (a counting sort: count,
prefix sum, fill, over CHUNKS chunks of balls, one task per chunk, so without atomics); then
one parallel loop over the bands splats each band's balls into that band's rows only.  A band
belongs to one thread, so the depth test is a plain read and store instead of a 64-bit atomic
minimum (a locked compare-and-swap: about an eighth of the atomic splat's time on the bench
frame), and the band's part of the visibility buffer (8 rows × 2560 samples × 8 B = 160 KB at
1280×720, aa 2) stays in cache while its balls are drawn.  Each sample ends with the same key
as in ``_soft_raster.splat_opaque`` (a minimum does not depend on the order), so the picture
is the same bit for bit.

The loops over chunks and bands hand out one iteration per task (``block_dim=1``), which
Taichi's CPU backend honours only for kernels compiled under ``runtime.TASK_LOOP_CONFIG``:
every call goes through ``runtime.task_per_iteration``. (Compiled with Taichi's defaults,
a loop of fewer than ~1,000 iterations runs on one thread.)

It pays while the balls' screen data stay in cache: each band reads its balls' screen data
through the lists, scattered over 16 B × n; hence MAX_BALLS."""
import taichi as ti

from ..runtime import task_per_iteration
from ._soft_common import Buffers, PACKED, cam_t, centre_span, nd_any1, nd_i32, nd_vec4
from ._soft_raster import splat_row

BAND_ROWS = 32
"""sample rows per band"""
MAX_BALLS = 200_000
"""a draw call of more balls uses the atomic splat (see module)"""
CHUNKS = 64
"""the balls are counted and listed in this many chunks, one task each (no atomics)"""


@ti.func
def _rows(scr: ti.template(), rad: ti.template(), rad_stride, offset, k, near, h):
    """(drawn 0/1, first row, last row) of ball offset + k."""
    s = scr[offset + k]
    y0, y1 = centre_span(s[1], s[2], h)
    return ti.cast((s[3] > near) & (rad[k * rad_stride] > 0.0) & (y0 <= y1), ti.i32), y0, y1


@ti.kernel
def count_bands(cam: cam_t, n: ti.i32, offset: ti.i32, scr: nd_vec4, rad: nd_any1, rad_stride: ti.i32,
                h: ti.i32, counts: ti.template(), start: ti.template()) -> ti.i32:
    """counts[c, b] = how many balls of chunk c (of CHUNKS: balls offset + k, k in
    [c·n/CHUNKS, (c + 1)·n/CHUNKS)) reach band b, each chunk counted by one task (no atomics);
    then, serially, counts[c, b] becomes where chunk c's entries of band b start, bands in order
    and chunks in order within a band, and start[b] where band b's do; returns the entries in all."""
    ti.loop_config(block_dim=1)
    for c in range(CHUNKS):
        for b in range(counts.shape[1]):
            counts[c, b] = 0
        for k in range(c * n // CHUNKS, (c + 1) * n // CHUNKS):
            drawn, y0, y1 = _rows(scr, rad, rad_stride, offset, k, cam[3, 3], h)
            if drawn:
                for b in range(y0 // BAND_ROWS, y1 // BAND_ROWS + 1):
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
def fill_bands(cam: cam_t, n: ti.i32, offset: ti.i32, scr: nd_vec4, rad: nd_any1, rad_stride: ti.i32,
               h: ti.i32, cursor: ti.template(), items: nd_i32):
    """items[start[b] .. start[b + 1]) lists the balls (k, of offset + k) that reach band b; cursor:
    count_bands' counts (each chunk's next entry per band), chunk by chunk as there."""
    ti.loop_config(block_dim=1)
    for c in range(CHUNKS):
        for k in range(c * n // CHUNKS, (c + 1) * n // CHUNKS):
            drawn, y0, y1 = _rows(scr, rad, rad_stride, offset, k, cam[3, 3], h)
            if drawn:
                for b in range(y0 // BAND_ROWS, y1 // BAND_ROWS + 1):
                    items[cursor[c, b]] = k
                    cursor[c, b] += 1


@ti.kernel
def splat_bands(vis: ti.template(), cam: cam_t, offset: ti.i32, rad: nd_any1, rad_stride: ti.i32, scr: nd_vec4,
                start: ti.template(), items: nd_i32):
    """Splat each band's balls into its rows (one band per task: their loads differ a lot)."""
    w, h = vis.shape[1], vis.shape[0]
    ti.loop_config(block_dim=1)
    for b in range(start.shape[0] - 1):
        for j in range(start[b], start[b + 1]):
            k = items[j]
            s = scr[offset + k]
            r = ti.cast(rad[k * rad_stride], ti.f32)
            y0, y1 = centre_span(s[1], s[2], h)
            for y in range(ti.max(y0, b * BAND_ROWS), ti.min(y1, b * BAND_ROWS + BAND_ROWS - 1) + 1):
                splat_row(PACKED, vis, vis, cam[3, 3], s, r, y, w, offset + k, True)


class Bands:
    """The band lists of a (h, w) sample grid: per chunk and band counts (then cursors), band
    starts (fields), the items (an i32 ti.ndarray that grows by doubling)."""

    def __init__(self, h: int):
        nb = -(-h // BAND_ROWS)
        self.h = h
        self.counts = ti.field(ti.i32, (CHUNKS, nb))
        self.start = ti.field(ti.i32, nb + 1)
        self.items = Buffers(k=ti.i32)

    def splat(self, vis, cam, n: int, offset: int, rad, rad_stride: int, scr) -> None:
        """Splat balls offset .. offset + n − 1, already projected into ``scr``, into ``vis``."""
        with task_per_iteration():
            total = count_bands(cam, n, offset, scr, rad, rad_stride, self.h, self.counts, self.start)
            self.items.count = 0
            self.items.reserve(max(total, 1))
            fill_bands(cam, n, offset, scr, rad, rad_stride, self.h, self.counts, self.items.k)
            splat_bands(vis, cam, offset, rad, rad_stride, scr, self.start, self.items.k)
