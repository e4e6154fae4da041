"""The target of a write, checked before any work: its suffix and directory, the file's size, the free space.

:func:`check_target` refuses an unknown suffix or a missing directory;
:func:`estimate_bytes` sizes the file; ``_check_space`` refuses what the device
or the file size limit (``ulimit -f``) cannot hold, and ``_cause`` names why a
write failed (:data:`NO_SPACE`, :data:`TOO_LARGE`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from typing import TYPE_CHECKING

import numpy as np

from ..errors import HarmonicError
from ..limits import format_bytes

if TYPE_CHECKING:
    import xarray as xr

__all__ = ['check_target', 'check_not_input', 'estimate_bytes', 'largest_file_bytes', 'SUFFIXES', 'NO_SPACE', 'TOO_LARGE']

#: Suffixes :func:`write` understands.
SUFFIXES = (".nc", ".csv", ".zarr")


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise HarmonicError(f"out: unknown file suffix {path.suffix or '(none)'!r} in {str(path)!r} "
                            f"(use {', '.join(SUFFIXES[:-1])} or {SUFFIXES[-1]})")
    return suffix


def _same_file(a: Path, b) -> bool:
    """Whether ``a`` and ``b`` are one file (the same device and inode: through a symlink or a hard link too)."""
    try:
        sa, sb = os.stat(a), os.stat(b)
    except (OSError, ValueError):
        return False
    return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def check_not_input(path: str | os.PathLike, inputs=(), *, option: str = "out") -> None:
    """Refuse a target that is one of the run's input files (by ``st_dev``/``st_ino``: also a symlink or hard link).

    Examples
    --------
    >>> check_not_input("a-file-that-does-not-exist.nc", ["another.csv"]) is None
    True
    """
    for given in inputs:
        if given is not None and _same_file(Path(path), given):
            raise HarmonicError(f"{option}: {str(path)!r} is the input file {str(given)!r}: writing would replace it; "
                                f"give another --{option}")


def check_target(path: str | os.PathLike, *, inputs=()) -> Path:
    """Check before any work that ``path`` can be written: a known suffix, an existing directory, not an input.

    ``inputs``: the files the run reads (paths); a target that is one of them (by
    ``st_dev``/``st_ino``, so also through a symlink or a hard link) is refused,
    so that a result never replaces its own input. Raises :class:`HarmonicError`
    naming the path; returns it as a Path.

    Examples
    --------
    >>> check_target("results/out.xlsx")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: out: unknown file suffix '.xlsx' in 'results/out.xlsx' (use .nc, .csv or .zarr)
    """
    path = Path(path)
    _suffix(path)
    check_not_input(path, inputs)
    directory = path.parent if str(path.parent) else Path(".")
    if path.is_dir() and path.suffix.lower() != ".zarr":
        raise HarmonicError(f"out: {str(path)!r} is a directory, give a file name ending in {path.suffix}")
    if not directory.is_dir():
        raise HarmonicError(f"out: cannot write {str(path)!r}: directory {str(directory)!r} does not exist")
    if not os.access(directory, os.W_OK):
        raise HarmonicError(f"out: cannot write {str(path)!r}: directory {str(directory)!r} is not writable")
    return path


def _is_lazy(ds: xr.Dataset) -> bool:
    return any(v.chunks is not None for v in ds.variables.values())


def estimate_bytes(ds: xr.Dataset, suffix: str = ".nc") -> int:
    """Estimated size [bytes] of the file :func:`write` makes of ``ds``.

    ``.nc`` and ``.zarr``: the arrays (strings counted as 8 bytes each); ``.csv``:
    100 bytes a row.

    Examples
    --------
    >>> import harmonic
    >>> ds = harmonic.sweep("iso10068-z", [16.0, 30.0])
    >>> 100 < estimate_bytes(ds) < 5000, estimate_bytes(ds, ".csv")
    (True, 2800)
    """
    if suffix == ".csv":                          # about 100 bytes a row (the padding counted)
        from .csv import csv_rows_estimate

        return 100 * csv_rows_estimate(ds) + 200
    return array_bytes(ds.variables.values())


def array_bytes(arrays) -> int:
    """Bytes of ``arrays`` (anything with ``dtype`` and ``shape``) as a file stores them: text 8 bytes a value."""
    total = 0
    for var in arrays:
        itemsize = 8 if var.dtype.kind in "OU" else var.dtype.itemsize
        total += int(np.prod(var.shape, dtype=float)) * itemsize
    return total


def _free_space(directory: Path) -> tuple[float, float]:
    """(bytes free on the device of ``directory``, the file size limit RLIMIT_FSIZE); inf where unknown."""
    free = limit = math.inf
    try:
        st = os.statvfs(directory)
        free = float(st.f_bavail * st.f_frsize)
    except (OSError, AttributeError):      # pragma: no cover - not POSIX
        pass
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if soft != resource.RLIM_INFINITY:
            limit = float(soft)
    except (ImportError, OSError, ValueError):   # pragma: no cover - not POSIX
        pass
    return free, limit


#: Causes of a failed write that :func:`write` names in its one-line error.
NO_SPACE, TOO_LARGE = "no space left on device", "file size limit exceeded"


def largest_file_bytes(ds: xr.Dataset, suffix: str) -> int:
    """The largest single file :func:`harmonic.io.write` makes of ``ds``: the whole file, or a Zarr store's largest array.

    ``ulimit -f`` limits each file, and a Zarr store is a directory of files (at
    most one array per chunk file; an unchunked array is one file).

    Examples
    --------
    >>> import harmonic
    >>> import numpy as np
    >>> ds = harmonic.sweep("all", np.geomspace(1, 1000, 2000))
    >>> largest_file_bytes(ds, ".zarr") < estimate_bytes(ds, ".zarr") / 2
    True
    """
    if suffix != ".zarr":
        return estimate_bytes(ds, suffix)
    sizes = [int(np.prod(v.shape, dtype=float)) * (8 if v.dtype.kind == "O" else v.dtype.itemsize)
             for v in ds.variables.values()]
    # the consolidated metadata (.zmetadata): every variable's attributes and layout, about 300 B each besides
    meta = 2 * (1024 + len(repr(ds.attrs)) + sum(300 + len(repr(v.attrs)) for v in ds.variables.values()))
    return max([*sizes, meta])


def _check_space(path: Path, directory: Path, nbytes: int, largest: int | None = None) -> None:
    """Refuse before writing what cannot fit: the free space on the device, the file size limit (per file)."""
    largest = nbytes if largest is None else largest
    free, limit = _free_space(directory)
    if nbytes > free:
        raise HarmonicError(f"out: cannot write {str(path)!r}: {NO_SPACE} (the file needs about "
                            f"{format_bytes(nbytes)}, {format_bytes(free)} free): free some space or write "
                            "elsewhere")
    if largest > limit:
        raise HarmonicError(f"out: cannot write {str(path)!r}: {TOO_LARGE} (the largest file needs about "
                            f"{format_bytes(largest)}, the limit, ulimit -f, is {format_bytes(limit)})")


def _cause(exc: BaseException | None, tmp: Path, directory: Path) -> str | None:
    """The plain cause of a failed write: an errno in the exception chain, else what the device says now."""
    import errno

    seen = set()
    first = exc
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        text = str(exc)
        if (isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)) or "errno = 28" in text \
                or "No space left" in text:
            return NO_SPACE
        if (isinstance(exc, OSError) and exc.errno == errno.EFBIG) or "errno = 27" in text \
                or "File too large" in text:
            return TOO_LARGE
        exc = exc.__cause__ or exc.__context__
    free, limit = _free_space(directory)
    try:
        size = os.stat(tmp).st_size
    except OSError:
        size = 0
    if free < (1 << 20):
        return NO_SPACE
    if size and size >= limit - (1 << 16):
        return TOO_LARGE
    if isinstance(first, OSError):
        return first.strerror or str(first)
    return None
