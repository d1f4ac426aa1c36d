"""CSV rows written by two Taichi kernels, one thread per row (numpy's csv_rows.py takes ~2 s
for a million rows of six numbers on this project's machines; this a fraction of it).

The same text as csv_rows.format_rows: ``prefix,id,c0,...,c5\\n`` with each number in fixed
point, q = |v|·10^d rounded half to even, whole = q // 10^d, fraction = q mod 10^d, a minus sign when
v < 0 and q > 0. Pass 1 counts each row's bytes; a cumulative sum gives each row's offset;
pass 2 writes the digits there.
"""
import numpy as np
import taichi as ti

from .. import runtime


@ti.func
def _count(q: ti.i64) -> ti.i32:
    n = 1
    while q >= 10:
        q //= 10
        n += 1
    return n


@ti.func
def _scaled(a: ti.f64, scale: ti.f64) -> ti.i64:
    """|a|·scale rounded half to even (as numpy's rint and Python's % formatting)."""
    s = ti.abs(a) * scale
    f = ti.floor(s)
    q = ti.cast(f, ti.i64)
    r = s - f
    if r > 0.5 or (r == 0.5 and q % 2 == 1):
        q += 1
    return q


@ti.func
def _put(buf: ti.template(), at: ti.i64, q: ti.i64, width: ti.i32):
    for j in range(width):  # serial inside the row's thread: digits from the right
        buf[at + width - 1 - j] = ti.u8(48 + q % 10)
        q //= 10


@ti.kernel
def _lengths(ids: ti.types.ndarray(ndim=1), cols: ti.types.ndarray(ndim=2), lens: ti.types.ndarray(ndim=1),
             head: ti.i32, scale: ti.f64, decimals: ti.i32):
    for i in range(ids.shape[0]):
        n = head + _count(ids[i]) + 1  # prefix + "," , id, "\n" or ","
        for c in range(cols.shape[1]):
            a = cols[i, c]
            q = _scaled(a, scale)
            n += 1 + _count(q // ti.cast(scale, ti.i64)) + 1 + decimals + ti.cast(a < 0 and q > 0, ti.i32)
        lens[i] = n


@ti.kernel
def _write(ids: ti.types.ndarray(ndim=1), cols: ti.types.ndarray(ndim=2), starts: ti.types.ndarray(ndim=1),
           prefix: ti.types.ndarray(ndim=1), out: ti.types.ndarray(ndim=1), scale: ti.f64, decimals: ti.i32):
    for i in range(ids.shape[0]):
        at = starts[i]
        for j in range(prefix.shape[0]):
            out[at + j] = prefix[j]
        at += prefix.shape[0]
        w = _count(ids[i])
        _put(out, at, ids[i], w)
        at += w
        unit = ti.cast(scale, ti.i64)
        for c in range(cols.shape[1]):
            out[at] = ti.u8(44)  # ","
            at += 1
            a = cols[i, c]
            q = _scaled(a, scale)
            if a < 0 and q > 0:
                out[at] = ti.u8(45)  # "-"
                at += 1
            whole = q // unit
            w = _count(whole)
            _put(out, at, whole, w)
            at += w
            out[at] = ti.u8(46)  # "."
            _put(out, at + 1, q % unit, decimals)
            at += 1 + decimals
        out[at] = ti.u8(10)  # "\n"


def format_rows(prefix: str, ids: np.ndarray, columns: list[np.ndarray], decimals: int) -> bytes:
    """As csv_rows.format_rows, for finite columns with |v|·10^d < 2^62 (the caller checks)."""
    runtime.init("cpu")
    ids = np.ascontiguousarray(ids, np.int64)
    cols = np.ascontiguousarray(np.column_stack(columns), np.float64)
    head = np.frombuffer((prefix + ",").encode(), np.uint8).copy()
    scale = float(10 ** decimals)
    lens = np.empty(len(ids), np.int64)
    _lengths(ids, cols, lens, len(head), scale, decimals)
    starts = np.zeros(len(ids), np.int64)
    np.cumsum(lens[:-1], out=starts[1:])
    out = np.empty(int(lens.sum()), np.uint8)
    _write(ids, cols, starts, head, out, scale, decimals)
    return out.tobytes()
