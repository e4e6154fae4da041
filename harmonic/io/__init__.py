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

:func:`write_arrays` writes the same ``.nc`` file from a sweep's plain arrays
(:func:`harmonic.sweep.sweep_arrays`) without importing xarray or pandas (what
``harmonic sweep`` does by default). The package loads its modules on first use.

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

import importlib

#: Public name -> the submodule that defines it, imported on first access (PEP 562): ``harmonic sweep`` writes
#: its NetCDF through :mod:`~harmonic.io.atomic` without importing xarray, which the reading and CSV modules need.
_EXPORTS = {
    "SWEEP_VARIABLES": "..sweep", "check_sweep": "..sweep",     # the sweep's data contract (re-exported)
    "publish": ".atomic", "publish_file": ".atomic", "remove_stale": ".atomic", "write": ".atomic",
    "write_arrays": ".atomic",
    "CSV_COLUMNS": ".csv", "save_model": ".model",
    "COMPLEX_DIM": ".netcdf", "declared_bytes": ".netcdf", "decode": ".netcdf", "encode": ".netcdf",
    "open_sweep": ".reading", "read": ".reading",
    "NO_SPACE": ".target", "SUFFIXES": ".target", "TOO_LARGE": ".target", "check_target": ".target",
    "estimate_bytes": ".target",
}

_SUBMODULES = ("atomic", "contents", "csv", "inputs", "model", "netcdf", "reading", "signals", "target", "writer")

__all__ = ["write", "write_arrays", "read", "open_sweep", "encode", "decode", "check_target", "check_sweep", "publish",
           "remove_stale", "save_model", "publish_file", "SWEEP_VARIABLES",
           "estimate_bytes", "declared_bytes", "CSV_COLUMNS", "SUFFIXES", "COMPLEX_DIM", "NO_SPACE", "TOO_LARGE"]


def __getattr__(name: str):
    """Import a public name's module, or a submodule (``harmonic.io.atomic``), on first access (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None and name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)       # the import system sets the attribute
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
