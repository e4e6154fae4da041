"""The tidy CSV of every result: one row per value, the same columns for every kind, written by polars.

The columns (:data:`CSV_COLUMNS`), the same for a sweep, a responses and a
respond Dataset:

- ``result``: the result kind (``attrs["kind"]``: ``sweep``, ``responses``, ``respond``);
- ``variant``; ``tool_mass_kg``: the tool mass of the variant [kg];
- ``excitation``: the excitation (respond: its label; a sine sweep: the sine force
  or acceleration, peak); ``measure``: ``steady`` or ``window 300 s``;
- ``frequency_Hz``: the excitation frequency (respond: the excitation's fundamental,
  empty for a random one);
- ``quantity``, ``value``, ``units``: what the number is, the number, its units;
- ``point``, ``point_name``; ``element``, ``element_id``; ``segment``: where the value
  belongs (empty where it is per variant; ``segment`` is the point's or element's body
  segment, or the segment itself for ``absorbed_segment``).

The quantities (:func:`quantities`): a sweep's ``inertia``, ``loss``, ``elasticity``
[W] and ``share`` [%] per point and ``total`` [W] (with ``force_amplitude`` [N] for
a prescribed acceleration); a responses Dataset's ``force_amplitude``,
``input_power``, ``impedance_modulus`` / ``_phase``, ``apparent_mass_modulus`` /
``_phase``, per point ``velocity_modulus``, ``acceleration_modulus``,
``transmissibility_modulus`` / ``_phase``, per element ``absorbed`` and per segment
``absorbed_segment``; a respond Dataset's ``total``, ``input_power``, ``a_rms``,
``a_hw``, ``force_rms``, per point ``inertia``, ``loss``, ``elasticity``, ``share``,
per element ``absorbed`` and per segment ``absorbed_segment``. Complex amplitudes
and the row energy terms are in the ``.nc`` only. Padding (NaN) is left out. Rows in
the order variant, excitation, frequency, quantity, place.

polars writes every number in the shortest form that reads back to the identical
double, in pieces of about 10^6 rows (memory bounded whatever the sweep's size).

Examples
--------
>>> CSV_COLUMNS[:4]
('result', 'variant', 'tool_mass_kg', 'excitation')
"""

from __future__ import annotations

import numpy as np

import xarray as xr
from ..errors import HarmonicError
from .netcdf import COMPLEX_DIM

__all__ = ["CSV_COLUMNS", "quantities"]

#: The columns of the tidy CSV of every result.
CSV_COLUMNS = ("result", "variant", "tool_mass_kg", "excitation", "measure", "frequency_Hz", "quantity", "point",
               "point_name", "element", "element_id", "segment", "value", "units")
_CSV_COLUMNS = CSV_COLUMNS        # the name before the contract
_PLACES = ("point", "element", "segment")
_ROW_DIMS = ("variant", "excitation", "frequency", *_PLACES)


def _csv_measure(ds: xr.Dataset) -> str:
    measure = str(ds.attrs.get("measure", ""))
    if measure == "window" and "window" in ds.attrs:
        measure = f"window {float(ds.attrs['window']):g} s"
    return measure


def _excitation_label(ds: xr.Dataset) -> str:
    """The ``excitation`` column of a result without an excitation dimension: the sine force or acceleration (peak)."""
    if ds.attrs.get("excitation") == "acceleration" and "acceleration" in ds.attrs:
        return f"sine acceleration {float(ds.attrs['acceleration']):g} m/s^2 peak"
    if "force_amplitude" in ds.attrs:
        return f"sine force {float(ds.attrs['force_amplitude']):g} N peak"
    return str(ds.attrs.get("excitation_description", ""))


def _phase(z: xr.DataArray) -> xr.DataArray:
    return z.copy(data=np.degrees(np.angle(z.values)))


def quantities(ds: xr.Dataset) -> list[tuple[str, xr.DataArray, str]]:
    """The ``(quantity, real DataArray, units)`` that the tidy CSV of ``ds`` holds, in row order (module docstring).

    Examples
    --------
    >>> import harmonic
    >>> [q for q, _, _ in quantities(harmonic.sweep("iso10068-z", [16.0]))]
    ['total', 'inertia', 'loss', 'elasticity', 'share']
    """
    kind = ds.attrs.get("kind", "sweep")
    units = lambda v: str(ds[v].attrs.get("units", ""))  # noqa: E731
    if kind == "responses":
        out = [(v, ds[v], units(v)) for v in ("force_amplitude", "input_power")]
        for v, u in (("impedance", "N s/m"), ("apparent_mass", "kg")):
            out += [(f"{v}_modulus", abs(ds[v]), u), (f"{v}_phase", _phase(ds[v]), "deg")]
        out += [("velocity_modulus", abs(ds.velocity), "m/s"), ("acceleration_modulus", abs(ds.acceleration), "m/s^2"),
                ("transmissibility_modulus", abs(ds.transmissibility), "1"),
                ("transmissibility_phase", _phase(ds.transmissibility), "deg")]
        return out + [(v, ds[v], units(v)) for v in ("absorbed", "absorbed_segment")]
    if kind == "respond":
        names = ("total", "input_power", "a_rms", "a_hw", "force_rms", "inertia", "loss", "elasticity", "share",
                 "absorbed", "absorbed_segment")
    else:
        names = ("force_amplitude",) * ("force_amplitude" in ds.data_vars) + ("total", "inertia", "loss",
                                                                              "elasticity", "share")
    return [(v, ds[v], units(v)) for v in names if v in ds.data_vars]


def _text(ds, name, i, index, n):
    """The string column ``name`` (a (variant, place) or (place,) coordinate) at the row's place index."""
    if index is None or name not in ds.coords:
        return np.full(n, None, dtype=object)
    c = ds[name]
    values = c.isel(variant=i).values if "variant" in c.dims else c.values
    return values.astype(str)[index]


def _frames_of(ds, i, fslice, qs, const):
    """Polars frames of variant ``i`` and the frequencies ``fslice``, rows sorted (excitation, frequency, quantity, place)."""
    import polars as pl

    frames = []
    freq = np.asarray(ds.frequency.values, dtype=float)
    fundamental = (np.asarray(ds.fundamental.values, dtype=float)
                   if "fundamental" in ds.coords and "excitation" in ds.dims else None)
    masses = ds.attrs.get("tool_mass")
    mass = None if masses is None else float(np.ravel(masses)[i] if np.ndim(masses) else masses)
    for q, (name, da, units) in enumerate(qs):
        sub = da.isel(variant=i)
        if "frequency" in sub.dims:
            sub = sub.isel(frequency=fslice)
        elif fslice.start:                                # a per-variant value: on the first piece only
            continue
        order = [d for d in ("excitation", "frequency", *_PLACES) if d in sub.dims]
        v = np.asarray(sub.transpose(*order).values, dtype=float)
        keep = np.isfinite(v)
        at = dict(zip(order, np.nonzero(keep)))
        n = int(keep.sum())
        if n == 0:
            continue
        x = at.get("excitation", np.zeros(n, dtype=np.int64))
        f = at.get("frequency", np.zeros(n, dtype=np.int64)) + (fslice.start or 0)
        fv = fundamental[x] if fundamental is not None else freq[f]
        place = next((d for d in _PLACES if d in at), None)
        k = at[place] if place else np.zeros(n, dtype=np.int64)
        seg = {"point": "point_segment", "element": "element_segment", "segment": "segment"}.get(place)
        frames.append(pl.DataFrame({
            "result": pl.repeat(const["result"], n, eager=True),
            "variant": pl.repeat(const["variant"][i], n, eager=True),
            "tool_mass_kg": pl.repeat(mass, n, eager=True, dtype=pl.Float64),
            "excitation": (pl.Series(const["excitations"]).gather(x) if "excitation" in at
                           else pl.repeat(const["excitation"], n, eager=True)),
            "measure": pl.repeat(const["measure"], n, eager=True),
            "frequency_Hz": pl.Series(fv, dtype=pl.Float64).fill_nan(None),
            "quantity": pl.repeat(name, n, eager=True),
            "point": pl.Series(ds.point.values.astype(np.int64)[k] if place == "point" else [None] * n,
                               dtype=pl.Int64),
            "point_name": pl.Series(_text(ds, "point_name", i, k if place == "point" else None, n), dtype=pl.String),
            "element": pl.Series(ds.element.values.astype(np.int64)[k] if place == "element" else [None] * n,
                                 dtype=pl.Int64),
            "element_id": pl.Series(_text(ds, "element_id", i, k if place == "element" else None, n),
                                    dtype=pl.String),
            "segment": pl.Series(_text(ds, seg, i, k if seg else None, n), dtype=pl.String),
            "value": v[keep],
            "units": pl.repeat(units, n, eager=True),
            "_x": x, "_f": f, "_q": np.full(n, q), "_k": k,
        }))
    if not frames:
        return None
    return pl.concat(frames).sort(["_x", "_f", "_q", "_k"], maintain_order=True).drop(["_x", "_f", "_q", "_k"])


def _rows_per_frequency(qs) -> int:
    return max(1, sum(int(np.prod([da.sizes[d] for d in da.dims if d in ("excitation", *_PLACES)])) for _, da, _ in qs))


def _csv_frames(ds: xr.Dataset, *, rows_per_chunk: int = 1_000_000):
    """The tidy CSV rows of ``ds`` (module docstring) as polars DataFrames of about ``rows_per_chunk`` rows.

    Rows in the order variant, excitation, frequency, quantity, place; the same
    rows whatever the chunk (pieces by variant and frequency range).
    """
    qs = quantities(ds)
    const = {"result": str(ds.attrs.get("kind", "sweep")), "variant": [str(v) for v in ds.variant.values],
             "measure": _csv_measure(ds), "excitation": _excitation_label(ds),
             "excitations": [str(x) for x in ds.excitation.values] if "excitation" in ds.dims else []}
    F = ds.sizes.get("frequency", 1)
    step = max(1, rows_per_chunk // _rows_per_frequency(qs))
    if "excitation" in ds.dims:
        step = F                                          # excitation before frequency in the row order
    for i in range(ds.sizes["variant"]):
        for j0 in range(0, F, step):
            frame = _frames_of(ds, i, slice(j0, min(F, j0 + step)), qs, const)
            if frame is not None:
                yield frame


def csv_rows_estimate(ds: xr.Dataset) -> int:
    """The number of rows of the tidy CSV of ``ds`` at most (padding counted).

    Examples
    --------
    >>> import harmonic
    >>> csv_rows_estimate(harmonic.sweep("iso10068-z", [16.0, 30.0]))
    26
    """
    n = 0
    for _, da, _ in quantities(ds):
        n += int(np.prod([da.sizes[d] for d in da.dims if d in _ROW_DIMS]))
    return n


def _check_csv(ds: xr.Dataset) -> None:
    """Raise a one-line HarmonicError unless ``ds`` is a result the tidy CSV can hold."""
    kind = ds.attrs.get("kind", "sweep")
    if kind not in ("responses", "respond"):
        missing = [v for v in ("inertia", "loss", "elasticity", "share") if v not in ds]
        if missing:
            raise HarmonicError(f"CSV needs a sweep Dataset; variable {missing[0]!r} is missing")
    for _, da, _ in quantities(ds):
        extra = [str(d) for d in da.dims if d not in _ROW_DIMS and d != COMPLEX_DIM]
        if extra:
            raise HarmonicError(f"CSV is written for sweeps, responses and respond results only; this Dataset "
                                f"has extra dims ({', '.join(extra)}): write .nc")


def _write_csv(ds: xr.Dataset, handle, bar=None, checkpoint=None) -> None:
    """Write the tidy CSV of ``ds`` to the binary file ``handle``; ``bar(bytes)`` and ``checkpoint()`` after each piece."""
    handle.write((",".join(CSV_COLUMNS) + "\n").encode())
    for frame in _csv_frames(ds):
        frame.write_csv(handle, include_header=False, line_terminator="\n")
        if bar is not None:
            bar(handle.tell())
        if checkpoint is not None:
            checkpoint()
