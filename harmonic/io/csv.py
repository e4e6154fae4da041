"""The tidy CSV of a result: one row per (variant, frequency, point, kind) of a sweep, written by polars.

The columns of a sweep are :data:`_CSV_COLUMNS` (see :mod:`harmonic.io` for what
they mean); a responses or respond Dataset brings its own rows (``CSV_COLUMNS``
and ``csv_rows`` of :mod:`harmonic.responses` and :mod:`harmonic.respond`).
polars writes every number in the shortest form that reads back to the identical
double, in pieces of about 10^6 rows (memory bounded whatever the sweep's size).

Examples
--------
>>> _CSV_COLUMNS[:3]
('variant', 'frequency_Hz', 'point')
"""

from __future__ import annotations

import csv

import numpy as np

import xarray as xr
from ..errors import HarmonicError
from .netcdf import COMPLEX_DIM

__all__ = []

_CSV_COLUMNS = ("variant", "frequency_Hz", "point", "point_name", "kind", "rms_power_W", "share_percent",
                "measure")
_KINDS = ("inertia", "loss", "elasticity")
_SWEEP_DIMS = ("variant", "frequency", "point")



def _csv_measure(ds: xr.Dataset) -> str:
    measure = str(ds.attrs.get("measure", ""))
    if measure == "window" and "window" in ds.attrs:
        measure = f"window {float(ds.attrs['window']):g} s"
    return measure


def _csv_frames(ds: xr.Dataset, *, rows_per_chunk: int = 1_000_000):
    """The tidy CSV rows of a sweep (see :mod:`harmonic.io`) as polars DataFrames of about ``rows_per_chunk`` rows.

    The string columns are gathered from the distinct names by index, the numbers
    are float64 columns; polars' CSV writer (:func:`_write_csv`) formats every
    float in the shortest form that reads back to the identical double (``16.0``,
    ``0.00009994803650234788``, ``1e-7``) and quotes a field only where it must.
    Rows in the order variant, frequency, point, kind; memory bounded by the chunk
    whatever the size of the sweep.
    """
    import polars as pl

    measure = _csv_measure(ds)
    power = np.stack([ds[k].transpose("variant", "frequency", "point").values for k in _KINDS], axis=-1)
    share = ds["share"].transpose("variant", "frequency", "point").values
    names = (ds["point_name"].transpose("variant", "point").values if "point_name" in ds.coords
             else np.full((ds.sizes["variant"], ds.sizes["point"]), "", dtype=object))
    V, F, P = share.shape
    frequency = np.asarray(ds.frequency.values, dtype=float)
    points = np.asarray(ds.point.values).astype(np.int64)
    kinds = pl.Series(_KINDS)
    step = max(1, rows_per_chunk // max(1, 3 * P))
    for i in range(V):                                              # row order: variant, frequency, point
        point_names = pl.Series([str(n) for n in names[i]])
        for j0 in range(0, F, step):
            j1 = min(F, j0 + step)
            keep = ~np.isnan(power[i, j0:j1, :, 0])                 # points a variant does not have: left out
            fi, pi = np.nonzero(keep)
            if fi.size == 0:
                continue
            row = np.repeat(np.arange(fi.size), 3)                  # each (frequency, point) on three rows
            point = pi[row]
            frame = pl.DataFrame({
                "variant": pl.repeat(str(ds.variant.values[i]), row.size, eager=True),
                "frequency_Hz": frequency[j0 + fi[row]],
                "point": points[point],
                "point_name": point_names.gather(point),
                "kind": kinds.gather(np.tile(np.arange(3), fi.size)),
                "rms_power_W": power[i, j0:j1][keep].ravel(),
                "share_percent": share[i, j0:j1][keep][row],
                "measure": pl.repeat(measure, row.size, eager=True),
            })
            yield frame


#: Rows of a responses/respond CSV written between two checks for a pending signal (about 0.1 s of work).
ROWS_PER_CHECK = 20_000

#: Datasets other than sweeps that have a tidy CSV: ``attrs["kind"]`` -> the module with ``CSV_COLUMNS`` and ``csv_rows``.
_TIDY = {"responses": "..responses", "respond": "..respond"}


def _check_csv(ds: xr.Dataset) -> None:
    """Raise a one-line HarmonicError unless ``ds`` is a sweep (or a responses/respond Dataset) the tidy CSV can hold."""
    if ds.attrs.get("kind") in _TIDY:
        return
    missing = [v for v in (*_KINDS, "share") if v not in ds]
    if missing:
        raise HarmonicError(f"CSV needs a sweep Dataset; variable {missing[0]!r} is missing")
    extra = [str(d) for d in ds.dims if d not in _SWEEP_DIMS and d != COMPLEX_DIM]
    if extra:
        raise HarmonicError(f"CSV is written for sweeps only (dims {', '.join(_SWEEP_DIMS)}); this Dataset has "
                            f"extra dims ({', '.join(extra)}): write .nc")


def _write_csv(ds: xr.Dataset, handle, bar=None, checkpoint=None) -> None:
    """Write the tidy CSV of ``ds`` to the binary file ``handle``; ``bar(bytes)`` and ``checkpoint()`` after each piece."""
    kind = _TIDY.get(ds.attrs.get("kind"))
    if kind is not None:                          # a responses or respond Dataset: its own tidy rows
        import importlib
        import io as _io

        module = importlib.import_module(kind, __package__)
        text = _io.TextIOWrapper(handle, encoding="utf-8", newline="")
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow(module.CSV_COLUMNS)
        import itertools

        rows = module.csv_rows(ds)
        while True:                               # in pieces: a pending SIGINT is delivered between them
            piece = list(itertools.islice(rows, ROWS_PER_CHECK))
            if not piece:
                break
            writer.writerows(piece)
            if bar is not None or checkpoint is not None:
                text.flush()
            if bar is not None:
                bar(handle.tell())
            if checkpoint is not None:
                checkpoint()
        text.flush()
        text.detach()
        return
    handle.write((",".join(_CSV_COLUMNS) + "\n").encode())
    for frame in _csv_frames(ds):
        frame.write_csv(handle, include_header=False, line_terminator="\n")
        if bar is not None:
            bar(handle.tell())
        if checkpoint is not None:
            checkpoint()
