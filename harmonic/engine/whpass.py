"""One pass of the digital Wh filter with the power sums of its input and output, compiled (numba) or scipy.

:func:`filter_moments` runs the second-order sections (transposed direct form II,
as :func:`scipy.signal.sosfilt`, the same state ``zi``) over a piece (axis, m)
and accumulates, per axis, the count, the sums of a, a^2, a^3, a^4 and the
maximum and minimum of the input and of the output, all in one loop over the
samples (the numba kernel; numba is imported on the first call, its code cached
on disk). Without numba (or with ``HARMONIC_ENGINE=numpy``) the same results
come from ``sosfilt`` and numpy reductions. The two agree to rounding (tests).

Examples
--------
>>> import numpy as np
>>> from harmonic.digital import wh_sos
>>> sos = np.array(wh_sos(5000.0))
>>> x = np.sin(np.arange(2000.0) / 10.0)[None, :]
>>> zi = np.zeros((sos.shape[0], 1, 2))
>>> y, zi, mx, my = filter_moments(sos, x, zi)
>>> y.shape, mx.shape, float(mx[0, 0])
((1, 2000), (1, 7), 2000.0)
"""

from __future__ import annotations

import numpy as np

__all__ = ["filter_moments", "power_sums", "compiled"]


def power_sums(x: np.ndarray) -> np.ndarray:
    """(axis, 7): count, sum a, a^2, a^3, a^4, max, min of (axis, m) ``x`` (numpy).

    Examples
    --------
    >>> power_sums(np.array([[1.0, -2.0]])).tolist()
    [[2.0, -1.0, 5.0, -7.0, 17.0, 1.0, -2.0]]
    """
    x2 = x * x
    return np.stack([np.full(x.shape[0], float(x.shape[1])), x.sum(axis=1), x2.sum(axis=1),
                     np.einsum("ij,ij->i", x2, x), np.einsum("ij,ij->i", x2, x2), x.max(axis=1), x.min(axis=1)],
                    axis=1)


def _kernel():
    from .whkernel import run

    return run


def compiled() -> bool:
    """True if the numba kernel is used (numba installed and not switched off by ``HARMONIC_ENGINE=numpy``).

    Examples
    --------
    >>> isinstance(compiled(), bool)
    True
    """
    from .compiled import available

    return available()


def filter_moments(sos: np.ndarray, x: np.ndarray, zi: np.ndarray):
    """``(y, zi, sums_x, sums_y)``: the filtered piece (axis, m), the new state (S, axis, 2), power sums (axis, 7).

    ``zi`` is updated in place by the compiled kernel and returned.
    """
    if compiled():
        x = np.ascontiguousarray(x, dtype=float)          # one layout: one compiled (and cached) signature
        y = np.empty(x.shape)
        mx = np.empty((x.shape[0], 7))
        my = np.empty((x.shape[0], 7))
        _kernel()(np.ascontiguousarray(sos, dtype=float), x, zi, y, mx, my)
        return y, zi, mx, my
    from scipy.signal import sosfilt

    y, zi = sosfilt(sos, x, axis=-1, zi=zi)
    return y, zi, power_sums(x), power_sums(y)
