"""Size a request before it runs: refuse what cannot fit in memory, in one line.

A result is estimated from its shape before anything is allocated; beyond the
memory available to the process (:func:`available_memory`: the machine's
``MemAvailable``, the ``ulimit -v`` address-space limit and the cgroup's memory
limit, whichever is least) the caller gets a :class:`~harmonic.errors.HarmonicError`
naming the size needed, the size available and what to do instead.
"""

from __future__ import annotations

import math
import os
import time

from .errors import HarmonicError

__all__ = ["available_memory", "check_memory", "check_expansion", "format_bytes", "READ_UNCHECKED", "MAX_EXPANSION"]

#: Fraction of the available memory a single request may use.
FRACTION = 0.8


def _meminfo() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` [bytes] (Linux), else physical memory; None if neither is known."""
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
        return None


def _read_int(path: str) -> int | None:
    try:
        with open(path, encoding="ascii") as fh:
            text = fh.read().strip()
    except OSError:
        return None
    try:
        return int(text)
    except ValueError:                 # "max": no limit
        return None


#: Where the cgroup file system and the process's cgroup list are (module constants: tests point them elsewhere).
CGROUP_ROOT, PROC_CGROUP = "/sys/fs/cgroup", "/proc/self/cgroup"


def _cgroup_free() -> int | None:
    """Bytes the process's memory cgroup still allows (v2 ``memory.max - memory.current``, v1 likewise); None if unlimited.

    The cgroup is found in ``/proc/self/cgroup`` (v2: the ``0::`` line; v1: the
    ``memory`` controller) under ``/sys/fs/cgroup``; a limit at or above 2^60 is none.
    """
    try:
        with open(PROC_CGROUP, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except OSError:
        return None
    free = None
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        if parts[0] == "0" and parts[1] == "":
            candidates = [(CGROUP_ROOT + parts[2].rstrip("/"), "memory.max", "memory.current"),
                          (CGROUP_ROOT, "memory.max", "memory.current")]
        elif "memory" in parts[1].split(","):
            candidates = [(CGROUP_ROOT + "/memory" + parts[2].rstrip("/"), "memory.limit_in_bytes",
                           "memory.usage_in_bytes"),
                          (CGROUP_ROOT + "/memory", "memory.limit_in_bytes", "memory.usage_in_bytes")]
        else:
            continue
        for directory, limit_name, usage_name in candidates:
            limit = _read_int(os.path.join(directory, limit_name))
            if limit is None or limit >= 1 << 60:
                continue
            usage = _read_int(os.path.join(directory, usage_name)) or 0
            left = max(limit - usage, 0)
            free = left if free is None else min(free, left)
            break
    return free


def _address_space_free() -> int | None:
    """Bytes of address space ``ulimit -v`` (RLIMIT_AS) still allows (limit less ``VmSize``); None if unlimited."""
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
    except (ImportError, OSError, ValueError):     # pragma: no cover - not POSIX
        return None
    if soft == resource.RLIM_INFINITY or soft < 0:
        return None
    used = 0
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    used = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    return max(int(soft) - used, 0)


def available_memory() -> int:
    """Bytes of memory available to a new allocation now: the least of what the machine, ``ulimit -v`` and the cgroup allow.

    The machine: ``MemAvailable`` of ``/proc/meminfo`` (physical memory if
    unknown); ``ulimit -v``: the address-space limit ``RLIMIT_AS`` less the
    process's ``VmSize``; the cgroup (a container): ``memory.max`` less
    ``memory.current`` (cgroup v2) or ``memory.limit_in_bytes`` less
    ``memory.usage_in_bytes`` (v1).

    Examples
    --------
    >>> available_memory() > 0
    True
    """
    values = [v for v in (_meminfo(), _address_space_free(), _cgroup_free()) if v is not None]
    return min(values) if values else 1 << 62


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


#: Bytes of arrays a file may declare whatever its size on disk (decimal: 64 MB).
READ_UNCHECKED = 64_000_000

#: Beyond :data:`READ_UNCHECKED`, the most a file's declared arrays may exceed its size on disk (a factor).
#: The NetCDF files of :func:`harmonic.io.write` are uncompressed (factor about 1); a Zarr store's
#: floating-point results compress by a few times at most. Zeros or never-written chunks compress by
#: 1000 times and more: a 1.5 MB file can declare 1.6 GB.
MAX_EXPANSION = 100


def check_expansion(declared: float, on_disk: float, *, what: str, hint: str = "open it lazily with xarray") -> None:
    """Raise a one-line :class:`HarmonicError` if a file declares far more than it holds (a compression bomb).

    A file whose arrays (their shapes times their item sizes, from the metadata
    alone) exceed both :data:`READ_UNCHECKED` and :data:`MAX_EXPANSION` times its
    size on disk is refused before any data is read, whatever memory is free.

    Parameters
    ----------
    declared : float
        Bytes the file's arrays take uncompressed [bytes].
    on_disk : float
        Bytes the file (or all files of a store) occupies [bytes].
    what : str, keyword-only
        The file, for the message (``"file 'x.nc'"``).
    hint : str, keyword-only
        What the user can do instead.

    Examples
    --------
    >>> check_expansion(8e6, 1e3, what="file 'small.nc'")        # below READ_UNCHECKED: always read
    >>> check_expansion(1.6e9, 1.5e6, what="file 'bomb.nc'")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: file 'bomb.nc' declares 1.6 GB of arrays in 1.5 MB on disk (1.07e+03 times; ...
    """
    if declared > READ_UNCHECKED and declared > MAX_EXPANSION * max(float(on_disk), 1.0):
        raise HarmonicError(f"{what} declares {format_bytes(declared)} of arrays in {format_bytes(on_disk)} on disk "
                            f"({declared / max(float(on_disk), 1.0):.3g} times; at most {MAX_EXPANSION} times beyond "
                            f"{format_bytes(READ_UNCHECKED)}): a compressed or sparse file too large to read whole; "
                            f"{hint}")
