"""BLAS thread control for the engine's many small and medium LAPACK/BLAS calls.

On a machine with few cores, OpenBLAS's own threads wait for each other on the
small matrices of a batched solve or of the window measure's contractions
(measured 5 to 15 times slower than one thread at load 4 on 2 cores, n = 120 to
200). The engine therefore runs such calls with one BLAS thread each, and
spreads independent chunks of lanes over its own threads instead
(:func:`harmonic.engine.steady.steady_batch`'s LAPACK path).
"""

from __future__ import annotations

import contextlib
import functools

__all__ = ["blas_threads"]


@functools.lru_cache(maxsize=1)
def _controller():
    """threadpoolctl's controller of the loaded BLAS libraries (found once), or None without threadpoolctl."""
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:                   # pragma: no cover - threadpoolctl is a dependency
        return None
    return ThreadpoolController()


@contextlib.contextmanager
def blas_threads(count):
    """Run the block with at most ``count`` BLAS threads (None or 0: leave as is), by threadpoolctl.

    The limit is the library's, process-wide, for the duration of the block.

    Examples
    --------
    >>> import numpy as np
    >>> with blas_threads(1):
    ...     x = np.linalg.solve(np.eye(3), np.ones(3))
    >>> x.tolist()
    [1.0, 1.0, 1.0]
    """
    controller = _controller() if count else None
    if controller is None:
        yield
        return
    with controller.limit(limits=int(count), user_api="blas"):
        yield
