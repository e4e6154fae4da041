"""Measured biodynamic curves for a fit: DataArrays, Datasets and CSV files, checked.

A measured curve is a complex quantity at distinct positive frequencies:

- an :class:`xarray.DataArray` of complex values with a ``frequency`` coordinate
  [Hz] (its ``units`` attribute, if any, must be ``Hz``);
- a path to a CSV file with a header row and one of the column sets
  ``frequency,modulus,phase`` (phase in degrees unless the header says
  ``phase [rad]``) or ``frequency,real,imag``. A column name may carry its unit in
  brackets or parentheses: ``frequency [Hz]``, ``phase (deg)``, ``modulus [N s/m]``;
  the default units are Hz, degrees and the quantity's SI unit (impedance N s/m,
  apparent mass kg, transmissibility 1); a different unit is an error. Lines
  starting with ``#`` are comments.

Several curves (fitted jointly, as Dong et al. fitted impedance and
transmissibility together) are an :class:`xarray.Dataset` (one variable per curve)
or a mapping ``name -> DataArray or path``.

Quantities: ``"impedance"`` (driving-point, N s/m), ``"apparent_mass"`` (kg),
``"transmissibility:<point id>"`` (V_point / V_drive, 1). For a Dataset or a
mapping, ``quantity`` may be a mapping ``name -> quantity``; otherwise a
variable's ``quantity`` attribute, or its name if that is a quantity, or the
``quantity`` string applies.

Weights: ``None`` (1 for the log-modulus and 1 per radian of phase), a number (both),
a pair ``(modulus, phase)``, or a mapping ``name -> one of these``.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import HarmonicError
from .fitkernel import QUANTITIES, Target

__all__ = ["Curve", "read_csv", "curves", "parse_quantity", "weights_for", "targets", "UNITS", "MAX_CSV_BYTES"]

#: SI unit of each quantity, and the spellings accepted in a CSV header.
UNITS = {"impedance": ("N s/m", {"n s/m", "ns/m", "n*s/m", "n.s/m", "n·s/m", "kg/s"}),
         "apparent_mass": ("kg", {"kg"}),
         "transmissibility": ("1", {"1", "-", ""})}

#: Largest CSV file read [bytes].
MAX_CSV_BYTES = 50_000_000

_DEG = {"deg", "degree", "degrees", "°"}
_RAD = {"rad", "radian", "radians"}


@dataclass(frozen=True)
class Curve:
    """One measured curve: name, quantity, point id (transmissibility), frequencies [Hz], complex values (SI)."""

    name: str
    quantity: str
    point: str | None
    frequency: np.ndarray
    values: np.ndarray


def parse_quantity(spec) -> tuple[str, str | None]:
    """``"impedance"`` -> ``("impedance", None)``; ``"transmissibility:z2"`` -> ``("transmissibility", "z2")``.

    Examples
    --------
    >>> parse_quantity("transmissibility:z2")
    ('transmissibility', 'z2')
    >>> parse_quantity("mobility")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: quantity must be impedance, apparent_mass or transmissibility:<point id>, got 'mobility'
    """
    if isinstance(spec, str):
        kind, sep, point = spec.partition(":")
        if kind in QUANTITIES and (kind == "transmissibility") == bool(sep and point):
            return kind, (point or None)
        if kind == "transmissibility":
            raise HarmonicError(f"quantity {spec!r}: name the point, 'transmissibility:<point id>'")
    raise HarmonicError(f"quantity must be impedance, apparent_mass or transmissibility:<point id>, got {spec!r}")


def _split_header(cell: str) -> tuple[str, str | None]:
    m = re.fullmatch(r"\s*([A-Za-z_]+)\s*(?:[\[(]\s*([^\])]*?)\s*[\])])?\s*", cell)
    if not m:
        raise HarmonicError(f"CSV header: cannot read the column name {cell!r} (a name, optionally a unit in [])")
    return m.group(1).lower(), (m.group(2) if m.group(2) is not None else None)


def read_csv(path: str | os.PathLike, quantity: str = "impedance", *, name: str | None = None) -> Curve:
    """Read a measured curve from a CSV file (see the module docstring for the formats).

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "z.csv")
    >>> _ = open(p, "w").write("frequency [Hz],modulus [N s/m],phase [deg]\\n16,208.6,22.5\\n31.5,250,40\\n")
    >>> c = read_csv(p)
    >>> c.frequency.tolist(), round(float(np.degrees(np.angle(c.values[0]))), 6)
    ([16.0, 31.5], 22.5)
    """
    kind, point = parse_quantity(quantity)
    path = Path(path)
    label = name or path.stem
    try:
        size = path.stat().st_size
        if not path.is_file():
            raise HarmonicError(f"data file {str(path)!r} is not a regular file")
        if size > MAX_CSV_BYTES:
            raise HarmonicError(f"data file {str(path)!r} is {size} bytes, more than {MAX_CSV_BYTES}")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise HarmonicError(f"data file {str(path)!r} not found") from None
    except UnicodeDecodeError as exc:
        raise HarmonicError(f"data file {str(path)!r} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise HarmonicError(f"data file {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].lstrip().startswith("#")
            and any(c.strip() for c in r)]
    where = path.name
    if not rows:
        raise HarmonicError(f"{where}: no header row (frequency,modulus,phase or frequency,real,imag)")
    header = [_split_header(c) for c in rows[0]]
    names = [h[0] for h in header]
    if names not in (["frequency", "modulus", "phase"], ["frequency", "real", "imag"]):
        raise HarmonicError(f"{where}: the columns must be frequency,modulus,phase or frequency,real,imag, "
                            f"got {','.join(names)}")
    units = dict(header)
    if units["frequency"] not in (None, "Hz"):
        raise HarmonicError(f"{where}: frequency must be in Hz, got {units['frequency']!r}")
    si, spellings = UNITS[kind]
    for col in names[1:]:
        u = units[col]
        if col != "phase" and u is not None and u.lower() not in spellings:
            raise HarmonicError(f"{where}: {col} of the {kind} must be in {si!r}, got {u!r}")
    phase_unit = (units.get("phase") or "deg").lower() if "phase" in units else None
    if phase_unit is not None and phase_unit not in _DEG | _RAD:
        raise HarmonicError(f"{where}: phase must be in deg or rad, got {units['phase']!r}")
    values = []
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != 3:
            raise HarmonicError(f"{where}: row {i} has {len(row)} fields, the header 3")
        try:
            values.append([float(x) for x in row])
        except ValueError:
            raise HarmonicError(f"{where}: row {i} is not three numbers: {','.join(row)[:80]!r}") from None
    if not values:
        raise HarmonicError(f"{where}: no data rows")
    a = np.array(values)
    bad = ~np.isfinite(a)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise HarmonicError(f"{where}: {names[c]} in data row {r + 1} is {float(a[r, c])!r} (NaN or infinite)")
    if names[1] == "modulus":
        if (a[:, 1] <= 0).any():
            r = int(np.nonzero(a[:, 1] <= 0)[0][0])
            raise HarmonicError(f"{where}: modulus in data row {r + 1} must be > 0, got {float(a[r, 1])!r}")
        phase = a[:, 2]
        if phase_unit in _RAD and (np.abs(phase) > 2.0 * math.pi).any():
            r = int(np.nonzero(np.abs(phase) > 2.0 * math.pi)[0][0])
            raise HarmonicError(f"{where}: phase in data row {r + 1} is {float(phase[r])!r}, more than 2 pi in modulus, "
                                "but the header declares radians (degrees? write 'phase [deg]')")
        z = a[:, 1] * np.exp(1j * (phase if phase_unit in _RAD else np.radians(phase)))
    else:
        z = a[:, 1] + 1j * a[:, 2]
    return _checked(Curve(label, kind, point, a[:, 0], z), where)


def _checked(c: Curve, where: str) -> Curve:
    """Frequencies > 0, finite, distinct; values finite and non-zero (their logarithm is fitted)."""
    from .sweep import check_frequency

    try:
        f = check_frequency(c.frequency)
    except HarmonicError as exc:
        raise HarmonicError(f"{where}: {exc}") from None
    v = np.asarray(c.values, dtype=complex)
    if v.shape != f.shape:
        raise HarmonicError(f"{where}: {v.size} values for {f.size} frequencies")
    bad = ~np.isfinite(v)
    if bad.any():
        raise HarmonicError(f"{where}: the value at {float(f[bad][0])!r} Hz is {complex(v[bad][0])!r} (NaN or infinite)")
    if (v == 0).any():
        raise HarmonicError(f"{where}: the value at {float(f[v == 0][0])!r} Hz is 0 (its logarithm is fitted)")
    order = np.argsort(f)
    return Curve(c.name, c.quantity, c.point, f[order], v[order])


def _from_array(da, name: str, quantity) -> Curve:
    from ._xarray import xr

    if not isinstance(da, xr.DataArray):
        raise HarmonicError(f"data {name!r} must be a DataArray, a Dataset or a CSV path, got {type(da).__name__}")
    if "frequency" not in da.coords or da.dims != ("frequency",):
        raise HarmonicError(f"data {name!r} must be 1-D along a 'frequency' coordinate [Hz], got dims {da.dims}")
    units = da["frequency"].attrs.get("units")
    if units not in (None, "Hz"):
        raise HarmonicError(f"data {name!r}: frequency must be in Hz, got {units!r}")
    if not np.iscomplexobj(da.values):
        raise HarmonicError(f"data {name!r} must be complex (modulus and phase), got dtype {da.dtype}")
    kind, point = parse_quantity(quantity)
    return _checked(Curve(name, kind, point, np.asarray(da["frequency"].values, float), da.values), f"data {name!r}")


def _quantity_for(name: str, obj, quantity) -> str:
    if isinstance(quantity, Mapping):
        if name not in quantity:
            raise HarmonicError(f"quantity: no entry for the data {name!r} (given for {', '.join(map(str, quantity))})")
        return quantity[name]
    attrs = getattr(obj, "attrs", {}) or {}
    if "quantity" in attrs:
        return attrs["quantity"]
    base = name.partition(":")[0]
    return name if base in QUANTITIES and base != "transmissibility" else quantity


def curves(data, quantity="impedance") -> list[Curve]:
    """The measured curves of ``data`` (DataArray, Dataset, CSV path or mapping of them), checked.

    Examples
    --------
    >>> import xarray as xr
    >>> da = xr.DataArray([1 + 1j, 2 + 1j], coords={"frequency": [10.0, 20.0]}, dims="frequency", name="z")
    >>> [(c.name, c.quantity) for c in curves(da)]
    [('z', 'impedance')]
    >>> curves(da.assign_coords(frequency=[10.0, -1.0]))
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: data 'z': frequency must be finite and > 0 Hz, got -1.0
    """
    from ._xarray import xr

    if isinstance(data, (str, os.PathLike)):
        return [read_csv(data, quantity if isinstance(quantity, str) else _quantity_for(Path(data).stem, None,
                                                                                          quantity))]
    if isinstance(data, xr.DataArray):
        name = str(data.name) if data.name is not None else "data"
        return [_from_array(data, name, _quantity_for(name, data, quantity))]
    if isinstance(data, xr.Dataset):
        items = {str(k): data[k] for k in data.data_vars}
    elif isinstance(data, Mapping):
        items = {str(k): v for k, v in data.items()}
    else:
        raise HarmonicError(f"data must be a DataArray, a Dataset, a CSV path or a mapping of them, got "
                            f"{type(data).__name__}")
    if not items:
        raise HarmonicError("data holds no curve to fit")
    out = []
    for name, obj in items.items():
        q = _quantity_for(name, obj, quantity)
        if isinstance(obj, (str, os.PathLike)):
            out.append(read_csv(obj, q, name=name))
        else:
            out.append(_from_array(obj.rename(name) if isinstance(obj, xr.DataArray) else obj, name, q))
    return out


def weights_for(curve: Curve, weights) -> tuple[float, float]:
    """The (log-modulus, phase) weights of a curve from the ``weights`` option (see the module docstring)."""
    w = weights
    if isinstance(w, Mapping):
        w = w.get(curve.name, 1.0)
    if w is None:
        w = 1.0
    pair = (w, w) if not isinstance(w, (tuple, list)) else tuple(w)
    if len(pair) != 2:
        raise HarmonicError(f"weights for {curve.name!r} must be a number or a pair (modulus, phase), got {w!r}")
    out = []
    for x in pair:
        if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)) or not (
                math.isfinite(x) and x >= 0):
            raise HarmonicError(f"weights for {curve.name!r} must be >= 0 and finite, got {w!r}")
        out.append(float(x))
    if out == [0.0, 0.0]:
        raise HarmonicError(f"weights for {curve.name!r} are both 0: the curve would not be fitted")
    return out[0], out[1]


def targets(model, items: list[Curve], weights) -> list[Target]:
    """The kernel's targets of the curves for a model (point ids resolved)."""
    out = []
    for c in items:
        point = None
        if c.quantity == "transmissibility":
            if c.point not in model.point_ids:
                raise HarmonicError(f"quantity of {c.name!r}: transmissibility to point {c.point!r}, but the model "
                                    f"has the points {', '.join(model.point_ids)}")
            point = model.point_ids.index(c.point)
        wm, wp = weights_for(c, weights)
        out.append(Target(c.quantity, point, c.frequency, c.values, np.full(c.frequency.size, wm),
                          np.full(c.frequency.size, wp)))
    return out
