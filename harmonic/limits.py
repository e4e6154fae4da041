"""Size a request before it runs: refuse what cannot fit in memory, in one line.

A result is estimated from its shape before anything is allocated; beyond the
memory the machine has available (``MemAvailable`` of ``/proc/meminfo`` on Linux,
physical pages elsewhere) the caller gets a :class:`~harmonic.errors.HarmonicError`
naming the size needed, the size available and what to do instead.
"""

from __future__ import annotations

import math
import os
import time

from .errors import HarmonicError

__all__ = ["available_memory", "check_memory", "format_bytes"]

#: Fraction of the available memory a single request may use.
FRACTION = 0.8


def available_memory() -> int:
    """Bytes of memory available to a new allocation now (``MemAvailable``; physical memory if unknown).

    Examples
    --------
    >>> available_memory() > 0
    True
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):   # pragma: no cover - non-POSIX
        return 1 << 62


def format_bytes(n: float) -> str:
    """``'1.5 GB'``-style text for a byte count (decimal units).

    Examples
    --------
    >>> format_bytes(1.5e9), format_bytes(2000)
    ('1.5 GB', '2 kB')
    """
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


#: A reading of the available memory younger than this [s] ...
RECENT = 1.0

#: ... answers a request for less than this fraction of it without reading again.
SMALL = 1.0 / 64

_LAST: list = [None, -math.inf, 0]          # (reader, time.monotonic(), bytes) of the last reading


def _available(nbytes: float) -> int:
    """:func:`available_memory`, or the last reading if it is recent and ``nbytes`` a small part of it.

    Reading ``/proc/meminfo`` costs about 50 us, a noticeable part of a small
    sweep; a request below :data:`SMALL` of a reading taken less than
    :data:`RECENT` s ago would need the available memory to fall by more than
    98 % in that time to be refused. The reading is tied to the function that
    made it (tests replace :func:`available_memory`).
    """
    reader = available_memory
    last_reader, when, value = _LAST
    now = time.monotonic()
    if last_reader is reader and now - when < RECENT and nbytes <= SMALL * value:
        return value
    value = reader()
    _LAST[:] = [reader, now, value]
    return value


def check_memory(nbytes: float, *, what: str, hint: str = "ask for fewer points") -> None:
    """Raise a one-line :class:`HarmonicError` if ``nbytes`` exceed :data:`FRACTION` of the available memory.

    Parameters
    ----------
    nbytes : float
        Estimated size of the result (and its working memory) [bytes].
    what : str, keyword-only
        What is being sized, for the message (``"the sweep (5 variants x 1e9 frequencies)"``).
    hint : str, keyword-only
        What the user can do instead.

    Examples
    --------
    >>> check_memory(1e3, what="a tiny result")
    >>> check_memory(1e30, what="the sweep")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: the sweep needs 1e+18 TB of memory, ... available: ask for fewer points
    """
    if not math.isfinite(nbytes) or nbytes > FRACTION * _available(nbytes):
        raise HarmonicError(f"{what} needs {format_bytes(nbytes)} of memory, {format_bytes(available_memory())} "
                            f"available: {hint}")
