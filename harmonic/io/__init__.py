"""Results on disk: NetCDF (lossless) and tidy CSV (for spreadsheets), written atomically.

Formats, chosen by the suffix of the path:

- ``.nc``: NetCDF-4 through xarray's ``h5netcdf`` engine. Everything in the
  Dataset is kept: variables, coordinates and all attributes. NetCDF has no
  complex type, so each complex variable (``displacement``) is stored with an
  extra trailing dimension ``complex = ["real", "imag"]`` and the variable
  attribute ``complex_encoding = "real_imag"``; :func:`read` (alias
  :func:`open_sweep`) turns it back into the complex variable. Any NetCDF reader
  opens the file as it is (``xarray.open_dataset(path)`` included).
- ``.csv``: tidy long form, one row per value, the same columns for every result
  kind (:data:`harmonic.io.csv.CSV_COLUMNS`: ``result, variant, tool_mass_kg,
  excitation, measure, frequency_Hz, quantity, point, point_name, element,
  element_id, segment, value, units``; see :mod:`harmonic.io.csv`). Padding is
  left out; complex values are in the ``.nc`` only. Written by polars (every number
  in the shortest form that reads back to the identical double), in pieces of
  about 10^6 rows.

Writes are atomic: the data go to a temporary file in the target directory,
which replaces the target only when complete (:func:`os.replace`); on any error
no file is left behind.

One module per concern: :mod:`~harmonic.io.netcdf` (the complex encoding of
NetCDF and Zarr), :mod:`~harmonic.io.csv` (the tidy CSV), :mod:`~harmonic.io.target`
(checks before a write: suffix, directory, size, free space), :mod:`~harmonic.io.atomic`
(the write and its rename), :mod:`~harmonic.io.model` (model files, :func:`save_model`),
:mod:`~harmonic.io.writer` (serialising, in a forked
process or here), :mod:`~harmonic.io.signals` (SIGINT and SIGTERM during a write),
:mod:`~harmonic.io.reading` (reading back).
"""

from __future__ import annotations

from ..sweep import SWEEP_VARIABLES, check_sweep   # the sweep's data contract (re-exported)
from .atomic import publish, publish_file, remove_stale, write
from .csv import CSV_COLUMNS
from .model import save_model
from .netcdf import COMPLEX_DIM, declared_bytes, decode, encode
from .reading import open_sweep, read
from .target import NO_SPACE, SUFFIXES, TOO_LARGE, check_target, estimate_bytes

__all__ = ["write", "read", "open_sweep", "encode", "decode", "check_target", "check_sweep", "publish",
           "remove_stale", "save_model", "publish_file", "SWEEP_VARIABLES",
           "estimate_bytes", "declared_bytes", "CSV_COLUMNS", "SUFFIXES", "COMPLEX_DIM", "NO_SPACE", "TOO_LARGE"]
