"""NetCDF and Zarr encoding: complex variables stored as a trailing ``complex = [real, imag]`` dimension.

NetCDF has no complex type: :func:`encode` stores each complex variable with an
extra trailing dimension ``complex`` and the attribute ``complex_encoding =
"real_imag"``, :func:`decode` turns it back (and string arrays read back as
objects into unicode arrays); :func:`declared_bytes` sizes a NetCDF-4 file's
arrays from its metadata alone.
"""

from __future__ import annotations

import os

import numpy as np

import xarray as xr
from ..errors import HarmonicError

__all__ = ['encode', 'decode', 'declared_bytes', 'COMPLEX_DIM']

#: Name of the extra dimension holding the real and imaginary parts in NetCDF.
COMPLEX_DIM = "complex"

def _require(module: str, message: str) -> None:
    """Raise the one-line HarmonicError ``message`` if ``module`` cannot be imported."""
    try:
        __import__(module)
    except ImportError:
        raise HarmonicError(message) from None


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
        if "complex_encoding" in var.attrs:
            if var.attrs["complex_encoding"] != "real_imag" or not var.dims or var.dims[-1] != COMPLEX_DIM \
                    or var.shape[-1] != 2 or var.dtype.kind != "f":
                raise HarmonicError(f"variable {name!r}: complex_encoding {var.attrs['complex_encoding']!r} needs "
                                    f"real numbers with a last dimension {COMPLEX_DIM!r} of size 2")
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


#: The ``NAME`` attribute netCDF-4 gives a dimension that is not a variable (never read as data).
_BARE_DIMENSION = b"This is a netCDF dimension but not a netCDF variable"


def _bare_dimension(obj) -> bool:
    """Whether an HDF5 dataset is a netCDF-4 dimension without a variable (a scale xarray does not load)."""
    name = obj.attrs.get("NAME", b"")
    return (name.encode() if isinstance(name, str) else bytes(name)).startswith(_BARE_DIMENSION)


def declared_bytes(path: str | os.PathLike) -> int:
    """Bytes the arrays of a NetCDF-4 (HDF5) file declare, read from its metadata alone (no data read).

    A few kB of file can declare arrays of terabytes (compressed or never
    written chunks); :func:`read` sizes them with this before loading anything.
    A netCDF-4 dimension without a variable of its name (an HDF5 dimension scale
    that is never read as data) counts nothing.

    Examples
    --------
    >>> import tempfile, os, harmonic
    >>> p = harmonic.io.write(harmonic.sweep("iso10068-z", [16.0]), os.path.join(tempfile.mkdtemp(), "s.nc"))
    >>> 0 < declared_bytes(p) < 10_000
    True
    """
    import h5py

    total = 0

    def visit(name, obj):
        nonlocal total
        if isinstance(obj, h5py.Dataset) and obj.shape is not None and not _bare_dimension(obj):
            itemsize = 8 if obj.dtype.kind == "O" else obj.dtype.itemsize
            total += int(np.prod(obj.shape, dtype=float)) * max(itemsize, 1)

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return total
