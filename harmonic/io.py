"""Sweep results on disk: NetCDF (lossless) and tidy CSV (for spreadsheets), written atomically.

Formats, chosen by the suffix of the path:

- ``.nc``: NetCDF-4 through xarray's ``h5netcdf`` engine. Everything in the
  Dataset is kept: variables, coordinates and all attributes. NetCDF has no
  complex type, so each complex variable (``displacement``) is stored with an
  extra trailing dimension ``complex = ["real", "imag"]`` and the variable
  attribute ``complex_encoding = "real_imag"``; :func:`read` (alias
  :func:`open_sweep`) turns it back into the complex variable. Any NetCDF reader
  opens the file as it is (``xarray.open_dataset(path)`` included).
- ``.csv``: tidy long form, one row per (variant, frequency, point, kind) with the
  columns ``variant, frequency_Hz, point, point_name, kind, rms_power_W, share_percent,
  measure``: ``kind`` is ``inertia``, ``loss`` or ``elasticity``, ``rms_power_W`` the
  RMS power [W] of that kind at the point, ``share_percent`` the point's share of the
  total power [%] (eq. 4.9, the same on the three rows of a point) and ``measure``
  the global ``measure`` attribute (``steady`` or ``window 300 s``). Points a variant
  does not have are left out. The complex displacement is not written to CSV.

Writes are atomic: the data go to a temporary file in the target directory,
which replaces the target only when complete (:func:`os.replace`); on any error
no file is left behind.
"""

from __future__ import annotations

import csv
import os
import stat
import tempfile
from pathlib import Path

import numpy as np

from ._xarray import xr     # xarray with its dask checks lazy: no dask import unless used
from .errors import HarmonicError

__all__ = ["write", "read", "open_sweep", "encode", "decode", "check_target", "publish", "SUFFIXES", "COMPLEX_DIM"]

#: Suffixes :func:`write` understands.
SUFFIXES = (".nc", ".csv")

#: Name of the extra dimension holding the real and imaginary parts in NetCDF.
COMPLEX_DIM = "complex"

_CSV_COLUMNS = ("variant", "frequency_Hz", "point", "point_name", "kind", "rms_power_W", "share_percent",
                "measure")
_KINDS = ("inertia", "loss", "elasticity")
_SWEEP_DIMS = ("variant", "frequency", "point")


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise HarmonicError(f"out: unknown file suffix {path.suffix or '(none)'!r} in {str(path)!r} "
                            f"(use {' or '.join(SUFFIXES)})")
    return suffix


def check_target(path: str | os.PathLike) -> Path:
    """Check before any work that ``path`` can be written: a known suffix, an existing directory.

    Raises :class:`HarmonicError` naming the path; returns it as a Path.

    Examples
    --------
    >>> check_target("results/out.xlsx")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: out: unknown file suffix '.xlsx' in 'results/out.xlsx' (use .nc or .csv)
    """
    path = Path(path)
    _suffix(path)
    directory = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise HarmonicError(f"out: {str(path)!r} is a directory, give a file name ending in {path.suffix}")
    if not directory.is_dir():
        raise HarmonicError(f"out: cannot write {str(path)!r}: directory {str(directory)!r} does not exist")
    if not os.access(directory, os.W_OK):
        raise HarmonicError(f"out: cannot write {str(path)!r}: directory {str(directory)!r} is not writable")
    return path


def _require_h5py() -> None:
    """NetCDF-4 through h5netcdf needs h5py; say so in one line if it is missing."""
    try:
        import h5py  # noqa: F401
    except ImportError:
        raise HarmonicError("NetCDF files need the h5py package (pip install h5py), or write .csv") from None


def encode(ds: xr.Dataset) -> xr.Dataset:
    """The Dataset as NetCDF can store it: complex variables split on a ``complex`` dimension.

    A complex variable ``x`` (dims ``d``) becomes a float variable with dims
    ``(*d, "complex")``, ``x[..., 0]`` the real and ``x[..., 1]`` the imaginary part,
    and the attribute ``complex_encoding = "real_imag"``. Unicode string arrays
    stay as they are (NetCDF-4 variable-length strings).

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> ds = xr.Dataset({"z": ("f", np.array([1 + 2j]), {"units": "m"})})
    >>> enc = encode(ds)
    >>> enc.z.dims, enc.z.values.tolist(), enc.z.attrs["complex_encoding"]
    (('f', 'complex'), [[1.0, 2.0]], 'real_imag')
    """
    out = ds.copy()
    for name, var in ds.variables.items():
        if np.iscomplexobj(var.values):
            if name in ds.coords:
                raise HarmonicError(f"cannot store complex coordinate {name!r} in NetCDF")
            parts = np.stack([var.values.real, var.values.imag], axis=-1)
            out[name] = xr.Variable((*var.dims, COMPLEX_DIM), parts,
                                    {**var.attrs, "complex_encoding": "real_imag"})
    if COMPLEX_DIM in out.dims:
        out = out.assign_coords({COMPLEX_DIM: (COMPLEX_DIM, ["real", "imag"],
                                               {"long_name": "Part of a complex value"})})
    return out


def decode(ds: xr.Dataset) -> xr.Dataset:
    """Inverse of :func:`encode`: rebuild complex variables, drop the ``complex`` dimension.

    String arrays read back as Python objects are turned into numpy unicode arrays,
    so ``decode(read_back)`` is identical to the Dataset that was written.

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> ds = xr.Dataset({"z": ("f", np.array([1 + 2j, -3j]), {"units": "m"})})
    >>> xr.testing.assert_identical(decode(encode(ds)), ds)
    """
    out = ds.copy()
    for name, var in ds.variables.items():
        if var.attrs.get("complex_encoding") == "real_imag":
            values = var.values[..., 0] + 1j * var.values[..., 1]
            attrs = {k: v for k, v in var.attrs.items() if k != "complex_encoding"}
            out[name] = xr.Variable(var.dims[:-1], values, attrs)
    if COMPLEX_DIM in out.variables:
        out = out.drop_vars(COMPLEX_DIM)
    for name, var in out.variables.items():
        if var.dtype == object and all(isinstance(v, str) for v in var.values.ravel()):
            strings = np.asarray(var.values.tolist(), dtype=str).reshape(var.shape)
            if name in out.indexes:
                out = out.assign_coords({name: (var.dims, strings, var.attrs)})
            else:
                out[name] = xr.Variable(var.dims, strings, var.attrs)
    return out


def _rows(ds: xr.Dataset):
    """Tidy CSV rows of a sweep Dataset (see the module docstring)."""
    measure = ds.attrs.get("measure", "")
    if measure == "window" and "window" in ds.attrs:
        measure = f"window {float(ds.attrs['window']):g} s"
    names = ds["point_name"].values if "point_name" in ds.coords else None
    power = {k: ds[k].transpose("variant", "frequency", "point").values for k in _KINDS}
    share = ds["share"].transpose("variant", "frequency", "point").values
    for i, variant in enumerate(ds.variant.values):
        for j, f in enumerate(ds.frequency.values):
            for p, point in enumerate(ds.point.values):
                if np.isnan(power["inertia"][i, j, p]):
                    continue
                name = str(names[i, p]) if names is not None else ""
                for k in _KINDS:
                    yield (str(variant), repr(float(f)), int(point), name, k,
                           repr(float(power[k][i, j, p])), repr(float(share[i, j, p])), measure)


def _check_csv(ds: xr.Dataset) -> None:
    """Raise a one-line HarmonicError unless ``ds`` is a sweep that the tidy CSV can hold."""
    missing = [v for v in (*_KINDS, "share") if v not in ds]
    if missing:
        raise HarmonicError(f"CSV needs a sweep Dataset; variable {missing[0]!r} is missing")
    extra = [str(d) for d in ds.dims if d not in _SWEEP_DIMS and d != COMPLEX_DIM]
    if extra:
        raise HarmonicError(f"CSV is written for sweeps only (dims {', '.join(_SWEEP_DIMS)}); this Dataset has "
                            f"extra dims ({', '.join(extra)}): write .nc")


def _write_csv(ds: xr.Dataset, handle) -> None:
    writer = csv.writer(handle, lineterminator="\n")
    writer.writerow(_CSV_COLUMNS)
    writer.writerows(_rows(ds))


def write(ds: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write a sweep Dataset to ``path`` (``.nc`` or ``.csv``), atomically.

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`harmonic.sweep` (dims variant, frequency, point).
    path : str or path-like
        Target file; the suffix chooses the format (see the module docstring).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    HarmonicError
        ``ds`` is not a Dataset; unknown suffix; the directory cannot be written (the
        message names the path); ``.csv`` for a Dataset with dims beyond (variant,
        frequency, point), e.g. a study (write ``.nc``). No file is created or changed
        in any of these cases.

    Examples
    --------
    >>> import tempfile, os, harmonic
    >>> d = tempfile.mkdtemp()
    >>> ds = harmonic.sweep("iso10068-z", [16.0, 90.0])
    >>> p = write(ds, os.path.join(d, "sweep.nc"))
    >>> xr.testing.assert_identical(read(p), ds)
    >>> print(open(write(ds, os.path.join(d, "sweep.csv"))).readline().strip())
    variant,frequency_Hz,point,point_name,kind,rms_power_W,share_percent,measure
    """
    if not isinstance(ds, xr.Dataset):
        raise HarmonicError(f"write takes an xarray.Dataset, got {type(ds).__name__}")
    path = Path(path)
    suffix = _suffix(path)
    if suffix == ".csv":
        _check_csv(ds)
    directory = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise HarmonicError(f"out: {str(path)!r} is a directory, give a file name ending in {suffix}")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    except OSError as e:
        raise HarmonicError(f"out: cannot write to {str(path)!r}: {e.strerror or e}") from None
    try:
        if suffix == ".csv":
            with os.fdopen(fd, "w", newline="", encoding="utf-8") as handle:
                _write_csv(ds, handle)
        else:
            os.close(fd)
            _require_h5py()
            encode(ds).to_netcdf(tmp, engine="h5netcdf")
        publish(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(e, OSError):
            raise HarmonicError(f"out: cannot write {str(path)!r}: {e.strerror or e}") from None
        raise
    return path


def _umask() -> int:
    """The process's umask: from ``/proc/self/status`` (Linux), else set and restored (not thread-safe)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


def publish(tmp: str | os.PathLike, path: str | os.PathLike) -> Path:
    """Move the finished temporary file ``tmp`` onto ``path`` (atomic), with the mode a new file would get.

    ``tempfile.mkstemp`` creates its file readable by the owner only (0600);
    the result should have the permissions of any file the user creates
    (``0666`` less the umask), or keep those of the file it replaces.

    Examples
    --------
    >>> import tempfile, os, stat
    >>> d = tempfile.mkdtemp()
    >>> fd, tmp = tempfile.mkstemp(dir=d); os.close(fd)
    >>> old = os.umask(0o022)
    >>> oct(stat.S_IMODE(os.stat(publish(tmp, os.path.join(d, "out.nc"))).st_mode))
    '0o644'
    >>> _ = os.umask(old)
    """
    path = Path(path)
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = 0o666 & ~_umask()
    os.chmod(tmp, mode)
    os.replace(tmp, path)
    return path


def read(path: str | os.PathLike) -> xr.Dataset:
    """Read a sweep written by :func:`write` (``.nc``), complex values decoded, into memory.

    Raises :class:`HarmonicError` naming the path if it is missing or not a
    NetCDF sweep file.

    Examples
    --------
    >>> read("no-such-file.nc")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: file 'no-such-file.nc' not found
    """
    path = Path(path)
    if not path.is_file():
        raise HarmonicError(f"file {str(path)!r} not found")
    if path.suffix.lower() != ".nc":
        raise HarmonicError(f"file {str(path)!r}: can only read NetCDF sweep files (.nc)")
    _require_h5py()
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
    except (OSError, ValueError) as e:
        raise HarmonicError(f"file {str(path)!r} is not a readable NetCDF file ({type(e).__name__})") from None
    return decode(ds)


#: Alias of :func:`read`.
open_sweep = read
