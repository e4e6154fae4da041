"""NetCDF and Zarr encoding: complex variables stored as a trailing ``complex = [real, imag]`` dimension.

NetCDF has no complex type: :func:`encode` stores each complex variable with an
extra trailing dimension ``complex`` and the attribute ``complex_encoding =
"real_imag"``, :func:`decode` turns it back (and string arrays read back as
objects into unicode arrays); :func:`declared_bytes` sizes a NetCDF-4 file's
arrays from its metadata alone. :func:`arrays_to_netcdf` writes the NetCDF file of a
Dataset given as plain arrays through h5netcdf itself, the file xarray's
``to_netcdf(engine="h5netcdf")`` makes of :func:`encode` of that Dataset, without
importing xarray or pandas (``harmonic sweep`` saves about half a second so).
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from ..errors import HarmonicError

if TYPE_CHECKING:
    import xarray as xr

__all__ = ['encode', 'decode', 'declared_bytes', 'arrays_to_netcdf', 'COMPLEX_DIM']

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
    import xarray as xr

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
    import xarray as xr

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


#: The label values of the ``complex`` dimension and its attrs (as :func:`encode` makes them).
_COMPLEX_COORD = (np.array(["real", "imag"]), {"long_name": "Part of a complex value"})


def _encoded(data_vars: dict, coords: dict) -> dict:
    """Name -> ``(dims, values, attrs, is_coord)`` as :func:`encode` stores them: complex split, ``complex`` last."""
    out = {}
    for group, is_coord in ((data_vars, False), (coords, True)):
        for name, (dims, values, attrs) in group.items():
            dims = (dims,) if isinstance(dims, str) else tuple(dims)
            values = np.asarray(values)
            if np.iscomplexobj(values):
                if is_coord:
                    raise HarmonicError(f"cannot store complex coordinate {name!r} in NetCDF")
                values = np.stack([values.real, values.imag], axis=-1)
                dims, attrs = (*dims, COMPLEX_DIM), {**attrs, "complex_encoding": "real_imag"}
            out[name] = (dims, values, dict(attrs), is_coord)
    if any(COMPLEX_DIM in v[0] for v in out.values()):
        out[COMPLEX_DIM] = ((COMPLEX_DIM,), *_COMPLEX_COORD, True)
    return out


def arrays_to_netcdf(data_vars: dict, coords: dict, attrs: dict, path: str | os.PathLike) -> None:
    """Write the NetCDF-4 file of ``xr.Dataset(data_vars, coords=coords, attrs=attrs)`` without xarray.

    ``data_vars`` and ``coords``: name -> ``(dims, values, attrs)`` (numpy arrays,
    as :class:`harmonic.sweep.SweepArrays` holds them). The file is what
    :func:`harmonic.io.write` makes of that Dataset (``encode(ds).to_netcdf(path,
    engine="h5netcdf")``): the same dimensions in order of first use, variables,
    attrs, complex encoding (:func:`encode`), CF encoding as xarray does it by
    default (``_FillValue`` NaN on floats, variable-length strings for text, the
    non-dimension coordinates a variable spans named in its ``coordinates``
    attribute) and contiguous storage; ``xarray.open_dataset`` reads identical
    Datasets from both (``tests/test_start_netcdf.py``). No fsync here.

    Examples
    --------
    >>> import tempfile, os, numpy as np, xarray as xr
    >>> p = os.path.join(tempfile.mkdtemp(), "a.nc")
    >>> arrays_to_netcdf({"z": ("f", np.array([1 + 2j]), {"units": "m"})},
    ...              {"f": ("f", np.array([16.0]), {"units": "Hz"})}, {"kind": "demo"}, p)
    >>> xr.open_dataset(p).z.dims
    ('f', 'complex')
    """
    import h5netcdf
    import h5py

    variables = _encoded(data_vars, coords)
    dims: dict = {}
    for name, (vdims, values, _, _) in variables.items():
        for d, n in zip(vdims, values.shape):
            dims.setdefault(d, n)
    extra = {name: v for name, v in variables.items() if v[3] and name not in dims}
    with h5netcdf.File(path, "w") as f:
        f.dimensions = dims
        for name, (vdims, values, vattrs, is_coord) in variables.items():
            text = values.dtype.kind in "UO"
            var = f.create_variable(name, dimensions=vdims, dtype=h5py.string_dtype() if text else values.dtype,
                                    fillvalue=np.nan if values.dtype.kind == "f" else None)
            var[...] = values.astype(object) if text else values
            for key, value in vattrs.items():
                var.attrs[key] = value
            if not is_coord:
                spanned = sorted(c for c, (cdims, _, _, _) in extra.items() if set(cdims) <= set(vdims))
                if spanned:
                    var.attrs["coordinates"] = " ".join(spanned)
        for key, value in attrs.items():
            f.attrs[key] = np.asarray(value) if isinstance(value, (list, tuple)) else value
