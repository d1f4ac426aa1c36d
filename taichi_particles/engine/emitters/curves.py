"""Over-life curves: piecewise-linear stops [[t, c1, ..., cw], ...], held at the ends.

Stops live in an emitter's value field (tunable); their count is compiled in, so
`curve` unrolls into one compare and one lerp per stop.
"""
import numpy as np
import taichi as ti


@ti.func
def curve(values: ti.template(), first: ti.template(), count: ti.template(), width: ti.template(), t):
    """The curve whose `count` stops of `width` values start at values[first], at t (f64):
    a ti.Vector of `width` float64."""
    row = ti.static(width + 1)
    out = ti.Vector([values[first + 1 + c] for c in ti.static(range(width))], dt=ti.f64)
    for k in ti.static(range(1, count)):
        a, b = ti.static(first + (k - 1) * row, first + k * row)
        ta, tb = values[a], values[b]
        if t > ta:
            w = ti.min((t - ta) / (tb - ta), 1.0)
            for c in ti.static(range(width)):
                out[c] = values[a + 1 + c] + w * (values[b + 1 + c] - values[a + 1 + c])
    return out


def curve_numpy(stops, t) -> np.ndarray:
    """The same curve in numpy (np.interp holds the ends too): values at t (M,), shape (M, width)."""
    stops = np.asarray(stops, dtype=np.float64)
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    return np.stack([np.interp(t, stops[:, 0], stops[:, 1 + c]) for c in range(stops.shape[1] - 1)], axis=1)
