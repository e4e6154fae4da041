"""Fault fresh result memory in before a kernel writes it (Linux ``MADV_POPULATE_WRITE``).

A dense sweep's Dataset is mostly new memory: 101 MB for 5 models x 10^5
frequencies. The operating system hands it out page by page, zeroing each page
at the first write. Inside the compiled kernel those first writes cost about as
much as the arithmetic (about 12 ms for 101 MB here), and a thread that faults
pages in while another core computes can be stalled by a virtual machine for
100 ms and more (see reports/performance.md).

:func:`prefault` asks the kernel to map and zero the pages of the given arrays
up front, in one system call per array (``madvise(MADV_POPULATE_WRITE)``,
Linux 5.14 and later), before any thread computes. The content of the arrays
is not changed (pages already mapped are left alone; fresh pages read as
zero, which ``np.empty`` allows). Only whole pages inside each array are
touched, never memory around it. Elsewhere (another OS, an older kernel) it
does nothing and the kernel faults pages in as before; the results are the
same either way.
"""

from __future__ import annotations

import sys
from functools import lru_cache

import numpy as np

__all__ = ["PAGE", "MIN_BYTES", "supported", "prefault"]

#: Granularity of the ranges handed to the kernel [bytes].
PAGE = 4096

#: Arrays smaller than this are left to fault in on their own [bytes].
MIN_BYTES = 1 << 22

_MADV_POPULATE_WRITE = 23          # <linux/mman.h>, Linux >= 5.14


@lru_cache(maxsize=1)
def _madvise():
    """libc's ``madvise`` via ctypes, or None off Linux."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.madvise
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    fn.restype = ctypes.c_int
    return fn


_STATE = {"ok": None}      # None: not tried yet; True/False: the kernel accepts MADV_POPULATE_WRITE


def supported() -> bool:
    """Whether :func:`prefault` can fault pages in here (Linux with ``MADV_POPULATE_WRITE``).

    Examples
    --------
    >>> isinstance(supported(), bool)
    True
    """
    if _STATE["ok"] is None:
        fn = _madvise()
        if fn is None:
            _STATE["ok"] = False
        else:
            probe = np.empty(3 * PAGE, dtype=np.uint8)
            start = -(-probe.ctypes.data // PAGE) * PAGE
            _STATE["ok"] = fn(start, PAGE, _MADV_POPULATE_WRITE) == 0
    return bool(_STATE["ok"])


def _ranges(arrays, min_bytes: int) -> list[tuple[int, int]]:
    """Page-aligned ``(start, stop)`` byte addresses inside each contiguous array of at least ``min_bytes``."""
    out = []
    for a in arrays:
        if a.nbytes < min_bytes or not (a.flags.c_contiguous or a.flags.f_contiguous) or not a.flags.writeable:
            continue
        start = -(-a.ctypes.data // PAGE) * PAGE                  # whole pages inside the array only
        stop = (a.ctypes.data + a.nbytes) // PAGE * PAGE
        if stop > start:
            out.append((start, stop))
    return out


def prefault(arrays, *, min_bytes: int = MIN_BYTES) -> int:
    """Map and zero the not yet mapped pages of ``arrays``, before a kernel writes them.

    One thread, on purpose: a thread that faults fresh pages in while another
    core computes can be stalled for 100 ms and more on a virtual machine; the
    kernel threads start after this returns.

    Parameters
    ----------
    arrays : iterable of ndarray
        Contiguous, writeable arrays (others, and arrays under ``min_bytes``,
        are skipped). Their values are not changed.
    min_bytes : int, keyword-only
        Smallest array worth a system call [bytes].

    Returns
    -------
    int
        Bytes handed to the kernel (0 where :func:`supported` is False).

    Examples
    --------
    >>> a = np.empty((8, 2**17))
    >>> n = prefault([a])
    >>> n in (0, (a.nbytes // PAGE - 1) * PAGE, a.nbytes // PAGE * PAGE)
    True
    """
    ranges = _ranges(list(arrays), min_bytes)
    if not ranges or not supported():
        return 0
    fn = _madvise()
    for a, b in ranges:
        fn(a, b - a, _MADV_POPULATE_WRITE)         # a failure only means the kernel faults those pages later
    return sum(b - a for a, b in ranges)
