"""Reading a file of :func:`harmonic.io.write` back: checked, sized before loading, complex values decoded.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import xarray as xr
from ..contract import upgrade
from ..errors import HarmonicError
from ..limits import check_expansion, check_memory
from .netcdf import _require, _require_h5py, declared_bytes, decode
from .contents import check_contents
from .writer import COMPLETE

__all__ = ['read', 'open_sweep']

def _check_readable(path: Path, suffixes=(".nc",)) -> None:
    """One-line errors for what is not a file of ours: missing, a directory, a FIFO or device, a wrong suffix."""
    if path.is_dir() and path.suffix.lower() != ".zarr":
        raise HarmonicError(f"file {str(path)!r} is a directory, not a sweep file (give a .nc file)")
    if not os.path.lexists(path) or not path.exists():
        raise HarmonicError(f"file {str(path)!r} not found")
    if path.suffix.lower() not in suffixes:
        raise HarmonicError(f"file {str(path)!r}: can only read NetCDF sweep files (.nc)")
    if path.suffix.lower() != ".zarr" and not stat.S_ISREG(os.stat(path).st_mode):
        raise HarmonicError(f"file {str(path)!r} is not a regular file")


def _store_bytes(store: Path) -> int:
    """Bytes of all regular files of a Zarr store (its size on disk, apparent sizes)."""
    total = 0
    for root, _, files in os.walk(store):
        for name in files:
            try:
                st = os.lstat(os.path.join(root, name))
            except OSError:
                continue
            if stat.S_ISREG(st.st_mode):
                total += st.st_size
    return total


def read(path: str | os.PathLike) -> xr.Dataset:
    """Read a Dataset written by :func:`write` (``.nc``, or a ``.zarr`` store), complex values decoded, into memory.

    The arrays the file declares are sized first, from its metadata alone
    (:func:`declared_bytes`); beyond the available memory, or beyond
    :data:`harmonic.limits.MAX_EXPANSION` times the file's size on disk (a
    compression bomb: :func:`harmonic.limits.check_expansion`), the read is refused
    in one line before any data is read. A file written before the data contract
    (:mod:`harmonic.contract`) gets the contract's names (:func:`harmonic.contract.upgrade`: the point's segment as
    ``point_segment``, the segment dimension labelled ``segment``). Raises
    :class:`HarmonicError` naming the path if it is missing, a
    directory, not a regular file or not a NetCDF file.

    Examples
    --------
    >>> read("no-such-file.nc")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: file 'no-such-file.nc' not found
    """
    path = Path(path)
    _check_readable(path, (".nc", ".zarr"))
    if path.suffix.lower() == ".zarr":
        _require("zarr", "Zarr stores need the zarr package (pip install zarr)")
        store = Path(os.path.realpath(path))      # one version, whole, even if a write replaces it meanwhile
        if not (store / COMPLETE).is_file():
            raise HarmonicError(f"file {str(path)!r} is an incomplete Zarr store (no completion marker "
                                f"{COMPLETE}: its write was interrupted or failed, or another program wrote it)")
        try:
            with xr.open_zarr(store) as ds:
                nbytes = sum(v.nbytes for v in ds.variables.values())
                check_memory(nbytes, what=f"reading {str(path)!r}",
                             hint="the store declares arrays larger than the memory; open it lazily with "
                                  "xarray.open_zarr")
                check_expansion(nbytes, _store_bytes(store), what=f"file {str(path)!r}",
                                hint="open it lazily with xarray.open_zarr")
                out = upgrade(decode(ds.load()))
        except HarmonicError:
            raise
        except (OSError, ValueError, KeyError) as e:
            raise HarmonicError(f"file {str(path)!r} is not a readable Zarr store ({type(e).__name__})") from None
        check_contents(out, where=f"file {str(path)!r}")
        return out
    _require_h5py()
    try:
        nbytes = declared_bytes(path)
    except (OSError, ValueError, TypeError) as e:
        raise HarmonicError(f"file {str(path)!r} is not a readable NetCDF file ({type(e).__name__})") from None
    check_memory(nbytes, what=f"reading {str(path)!r}",
                 hint="the file declares arrays larger than the memory; open it lazily with xarray.open_dataset")
    check_expansion(nbytes, os.stat(path).st_size, what=f"file {str(path)!r}",
                    hint="open it lazily with xarray.open_dataset")
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
    except (OSError, ValueError, TypeError, KeyError, AttributeError, IndexError) as e:
        raise HarmonicError(f"file {str(path)!r} is not a readable NetCDF file ({type(e).__name__})") from None
    try:
        out = upgrade(decode(ds))
    except HarmonicError as e:
        raise HarmonicError(f"file {str(path)!r}: {e}") from None
    check_contents(out, where=f"file {str(path)!r}")      # numeric attributes are numbers, powers can be
    return out


#: Alias of :func:`read`.
open_sweep = read
