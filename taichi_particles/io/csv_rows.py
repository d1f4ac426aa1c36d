"""CSV rows of a whole frame at once: by Taichi kernels (csv_kernel.py) or numpy (here,
the reference the kernels are tested against). Python's % formatting takes ~2 s for a
million rows of nine numbers; the kernels take a fraction of that.

Each number is written in fixed point: ``-1.250000``. A value v with `decimals` d is
written as round(|v|·10^d) split into integer and fraction digits, so the text is v to
±0.5·10^-d (d = 6: 0.5 µm for positions in metres, 0.5 µm/s for velocities). Columns
with a NaN, an infinity or a value too large for int64 after scaling are written with
Python's "%.{d}f" instead (slow, but exact to the same rounding).
"""
from __future__ import annotations

import numpy as np

DECIMALS = 6
"""digits after the point"""
_LIMIT = 2.0 ** 62
_QUADS = np.frombuffer("".join(f"{k:04d}" for k in range(10_000)).encode(), np.uint8).reshape(-1, 4)
"""ASCII of 0000..9999"""
"""largest |v|·10^d written by the vectorised path"""


def _digits(q: np.ndarray, width: int) -> np.ndarray:
    """Decimal digits of non-negative integers q (n,), right-aligned with leading zeros: (n, width) ASCII."""
    out = np.empty((len(q), width), np.uint8)
    small = len(q) and q.max() < 2 ** 31
    q = q.astype(np.int32) if small else q.copy()  # int32 division is about twice as fast
    j = width
    while j >= 4:  # four digits per division, looked up
        q, r = np.divmod(q, 10_000)
        out[:, j - 4:j] = _QUADS[r]
        j -= 4
    if j:
        out[:, :j] = _QUADS[q][:, 4 - j:]
    return out


def _count_digits(q: np.ndarray, width: int) -> np.ndarray:
    """Number of decimal digits of q (n,) ≥ 0, at least 1, at most width."""
    n = np.ones(len(q), np.int64)
    for k in range(1, width):
        n += q >= 10 ** k
    return n


def _integer_field(q: np.ndarray, negative=None):
    """ASCII (n, w) and validity mask (n, w) of the integers q ≥ 0 with an optional minus sign."""
    width = max(1, len(str(int(q.max())))) if len(q) else 1
    chars = _digits(q, width)
    keep = np.arange(width)[None, :] >= (width - _count_digits(q, width))[:, None]
    if negative is None:
        return chars, keep
    sign = np.full((len(q), 1), ord("-"), np.uint8)
    return np.hstack([sign, chars]), np.hstack([negative[:, None], keep])


def _float_field(values: np.ndarray, decimals: int):
    """ASCII and mask of values in fixed point with `decimals` digits, or None if they need the slow path."""
    a = np.asarray(values, np.float64)
    scaled = np.rint(np.abs(a) * 10.0 ** decimals)
    if not np.all(np.isfinite(scaled)) or (scaled.size and scaled.max() >= _LIMIT):
        return None
    q = scaled.astype(np.int64)
    whole, frac = np.divmod(q, 10 ** decimals)
    chars, keep = _integer_field(whole, (a < 0) & (q > 0))
    point = np.full((len(a), 1), ord("."), np.uint8)
    fraction = _digits(frac, decimals)
    return (np.hstack([chars, point, fraction]),
            np.hstack([keep, np.ones((len(a), 1 + decimals), bool)]))


def format_rows(prefix: str, ids: np.ndarray, columns: list[np.ndarray], decimals: int = DECIMALS,
                engine: str = "taichi") -> bytes:
    """Rows ``prefix,id,c0,c1,...\\n`` as one bytes object.

    Args:
        prefix: text put first on every row (e.g. "3,0.25" for frame 3 at t = 0.25 s).
        ids: (n,) non-negative integers, the first varying column.
        columns: arrays (n,) of numbers, written in fixed point with `decimals` digits.
        engine: "taichi" (csv_kernel.py, fastest) or "numpy" (here); both give the same bytes.
    """
    n = len(ids)
    if n == 0:
        return b""
    if not all(np.all(np.isfinite(c)) and np.abs(c).max() * 10.0 ** decimals < _LIMIT for c in columns):
        return _slow_rows(prefix, ids, columns, decimals)
    if engine == "taichi":
        from . import csv_kernel

        return csv_kernel.format_rows(prefix, ids, columns, decimals)
    fields = [_integer_field(np.asarray(ids, np.int64))]
    for col in columns:
        field = _float_field(col, decimals)
        if field is None:  # NaN, inf or huge: Python formatting for this frame
            return _slow_rows(prefix, ids, columns, decimals)
        fields.append(field)
    head = np.frombuffer((prefix + ",").encode(), np.uint8)
    parts, masks = [np.broadcast_to(head, (n, len(head)))], [np.ones((n, len(head)), bool)]
    comma = np.full((n, 1), ord(","), np.uint8)
    for k, (chars, keep) in enumerate(fields):
        end = comma if k < len(fields) - 1 else np.full((n, 1), ord("\n"), np.uint8)
        parts += [chars, end]
        masks += [keep, np.ones((n, 1), bool)]
    return np.hstack(parts)[np.hstack(masks)].tobytes()


def _slow_rows(prefix: str, ids, columns, decimals: int) -> bytes:
    fmt = f"{prefix},%d" + f",%.{decimals}f" * len(columns) + "\n"
    rows = zip(np.asarray(ids).tolist(), *(np.asarray(c, np.float64).tolist() for c in columns))
    return "".join(fmt % row for row in rows).encode()
