"""What a file read back must hold to be used: numeric attributes that are numbers, RMS powers that can be.

:func:`check_contents` is called by :func:`harmonic.io.read` on every file, so that
``harmonic compare`` and ``harmonic plot`` (and a library caller) get one line
naming the attribute or variable of a hand-made or damaged file, instead of a
traceback or a table of meaningless shares. :func:`printable` is how a name
read from a file (a variant) is shown on a terminal: control characters escaped.
"""

from __future__ import annotations

import math

import numpy as np

import xarray as xr

from ..errors import HarmonicError
from .inputs import short

__all__ = ["check_contents", "printable", "NUMERIC_ATTRS"]

#: Attributes that are numbers when present: name -> whether 0 is allowed.
NUMERIC_ATTRS = {"window": False, "force_amplitude": False, "acceleration": False, "tool_mass": True}

_POWERS = ("inertia", "loss", "elasticity", "total")


def printable(text) -> str:
    """``text`` with control characters (terminal escapes) shown as ``\\x1b``-style escapes.

    Examples
    --------
    >>> printable("\\x1b[31mred\\x1b[0m")
    '\\\\x1b[31mred\\\\x1b[0m'
    >>> printable("dong2007-v1")
    'dong2007-v1'
    """
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def _number(name: str, value, zero: bool, where: str) -> None:
    values = np.atleast_1d(np.asarray(value, dtype=object)).ravel()
    for x in values:
        ok = isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))
        if not ok or not math.isfinite(float(x)) or float(x) < 0 or (float(x) == 0 and not zero):
            raise HarmonicError(f"{where}: attribute {name} must be a number {'>= 0' if zero else '> 0'}, "
                                f"got {short(x)}")


def check_contents(ds: xr.Dataset, *, where: str = "file") -> None:
    """Raise one line naming what makes ``ds`` unusable: a numeric attribute that is not one, impossible powers.

    Checked: the attributes of :data:`NUMERIC_ATTRS` when present; ``measure``
    ``"window"`` with its ``window``; for a file with RMS powers (``inertia`` ...
    ``total``): its ``tool_mass`` (unless varied), no negative or infinite power,
    shares within [0, 100] %, some total > 0, no frequency twice.

    Examples
    --------
    >>> import harmonic
    >>> ds = harmonic.sweep("iso10068-z", [16.0, 90.0])
    >>> check_contents(ds)
    >>> check_contents(ds.assign_attrs(force_amplitude="lots"))
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: file: attribute force_amplitude must be a number > 0, got 'lots'
    """
    for name, zero in NUMERIC_ATTRS.items():
        if name in ds.attrs:
            _number(name, ds.attrs[name], zero, where)
    if ds.attrs.get("measure") == "window" and "window" not in ds.attrs and "window" not in ds.variables:
        raise HarmonicError(f"{where}: measure is 'window' but the attribute window is missing")
    if not all(k in ds.data_vars for k in ("inertia", "total")):
        return
    if "tool_mass" not in ds.attrs and "tool_mass" not in ds.variables:
        raise HarmonicError(f"{where}: the attribute tool_mass is missing (not a file of harmonic sweep?)")
    for name in _POWERS:
        if name not in ds.data_vars or ds[name].chunks is not None:
            continue
        v = np.asarray(ds[name].values, dtype=float)
        with np.errstate(invalid="ignore"):
            if np.isinf(v).any():
                raise HarmonicError(f"{where}: variable {name!r} holds inf: not a result of harmonic")
            if (v < 0).any():
                raise HarmonicError(f"{where}: variable {name!r} holds negative powers (an RMS power is >= 0)")
    total = np.asarray(ds["total"].values, dtype=float)
    if not (np.nan_to_num(total) > 0).any():
        raise HarmonicError(f"{where}: the total power is zero or NaN everywhere: nothing to compare or draw")
    if "share" in ds.data_vars and ds["share"].chunks is None:
        share = np.asarray(ds["share"].values, dtype=float)
        with np.errstate(invalid="ignore"):
            if (np.abs(share) > 100.0 * (1 + 1e-9)).any() or (share < 0).any():
                raise HarmonicError(f"{where}: variable 'share' is outside [0, 100] %")
    if "frequency" in ds.coords and ds["frequency"].ndim == 1:
        f = np.asarray(ds["frequency"].values, dtype=float)
        if np.unique(f).size != f.size:
            raise HarmonicError(f"{where}: a frequency appears twice in the coordinate frequency")
