"""The compiled kernel of :mod:`harmonic.engine.whpass` (numba; imported only by it, on first use).

Defined at module level so that numba's on-disk cache (``cache=True``) serves
later processes without compiling again.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["run", "step"]


@njit(inline="always")
def step(v, s1, s2, s3, s4, hi, lo):      # pragma: no cover - compiled
    v2 = v * v
    return s1 + v, s2 + v2, s3 + v2 * v, s4 + v2 * v2, max(hi, v), min(lo, v)


@njit(cache=True, nogil=True)
def run(sos, x, zi, y, mx, my):           # pragma: no cover - compiled
    A, n = x.shape
    S = sos.shape[0]
    for a in range(A):
        z = zi[:, a, :].copy()
        s1 = s2 = s3 = s4 = t1 = t2 = t3 = t4 = 0.0
        hx = hy = -np.inf
        lx = ly = np.inf
        for i in range(n):
            v = x[a, i]
            u = v
            for s in range(S):
                w = sos[s, 0] * u + z[s, 0]
                z[s, 0] = sos[s, 1] * u - sos[s, 4] * w + z[s, 1]
                z[s, 1] = sos[s, 2] * u - sos[s, 5] * w
                u = w
            y[a, i] = u
            s1, s2, s3, s4, hx, lx = step(v, s1, s2, s3, s4, hx, lx)
            t1, t2, t3, t4, hy, ly = step(u, t1, t2, t3, t4, hy, ly)
        zi[:, a, :] = z
        mx[a, 0] = my[a, 0] = n
        mx[a, 1], mx[a, 2], mx[a, 3], mx[a, 4], mx[a, 5], mx[a, 6] = s1, s2, s3, s4, hx, lx
        my[a, 1], my[a, 2], my[a, 3], my[a, 4], my[a, 5], my[a, 6] = t1, t2, t3, t4, hy, ly
