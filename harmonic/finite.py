"""One check that a result holds no number that double precision could not carry: no inf, no stray NaN.

:func:`check_result` is called by the result builders (:func:`harmonic.respond`,
:func:`harmonic.responses`, :func:`harmonic.sweep`) and by :func:`harmonic.io.write`
before anything is written, so that a run whose numbers overflowed (a force of
1e200 N, an acceleration of 1e308 m/s^2, a frequency of 1e300 Hz) or underflowed
into 0/0 (a pulse of 1e-320 N) fails with one line naming the variable and where,
instead of a file or a table full of ``inf`` and ``nan``.

What counts as a stray NaN: NaN marks, by contract, the points or elements a
variant does not have (padding to the largest model), the exchanges of a point
with an element that does not touch it, and an ``integration_error`` that does
not apply (a steady state). So:

- ``inf`` (or a complex number with an infinite part) is refused everywhere;
- NaN is refused in a variable without a ``point`` or ``element`` dimension
  (``total``, ``input_power``, ``a_rms``, ``impedance``, ...), except
  ``integration_error``; a segment, line, element or (study) parameter dimension marks padding too (only inf is refused there);
- NaN is refused at the points a variant has (``point_id`` or ``point_name`` not
  empty) in a variable whose only padded dimension is ``point`` (``inertia``,
  ``share``, ``displacement``, ...).

Lazy (dask-backed) variables are not computed here; their builder checks each piece.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .errors import HarmonicError

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["check_result", "NAN_ALLOWED"]

#: Variables whose NaN means "does not apply" (never checked for NaN; inf is still refused).
NAN_ALLOWED = frozenset({"integration_error"})

_PADDED = ("point", "element", "via", "line", "segment", "parameter")


def _where(var: xr.DataArray, index: tuple) -> str:
    parts = []
    for dim, i in zip(var.dims, index):
        if dim in var.coords and var[dim].ndim == 1:
            value = var[dim].values[i]
            if isinstance(value, (float, np.floating)):
                parts.append(f"{dim}={float(value):g}" + (" Hz" if dim == "frequency" else ""))
            elif isinstance(value, (int, np.integer)):
                parts.append(f"{dim}={int(value)}")
            else:
                parts.append(f"{dim}={str(value)[:40]!r}")
        else:
            parts.append(f"{dim} {int(i) + 1}")
    return ", ".join(parts)


def _present(ds: xr.Dataset, var: xr.DataArray):
    """A boolean mask (broadcast to ``var``) of the points a variant has; None where no padding is known."""
    for name in ("point_id", "point_name"):
        if name in ds.coords and set(ds[name].dims) <= set(var.dims) and "point" in ds[name].dims:
            mask = ds[name].astype(str) != ""
            return mask.broadcast_like(var).transpose(*var.dims).values
    return None


def check_result(ds: xr.Dataset, *, what: str = "result") -> None:
    """Raise one line naming the first variable (and where) that is inf, or NaN where a number is due.

    Parameters
    ----------
    ds : xarray.Dataset
        A result (sweep, responses, respond, study) or any Dataset about to be written.
    what : str, keyword-only
        What ``ds`` is, for the message (default ``"result"``).

    Raises
    ------
    HarmonicError
        ``result: 'total' is inf at variant=iso10068-z, frequency=16 Hz: beyond double precision ...``.

    Examples
    --------
    >>> import xarray as xr
    >>> ds = xr.Dataset({"total": ("frequency", [1.0, np.inf])}, coords={"frequency": [16.0, 90.0]})
    >>> check_result(ds)
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: result: 'total' is inf at frequency=90 Hz: beyond double precision (an amplitude, mass or frequency too large or too small for the model)
    >>> check_result(ds.isel(frequency=[0]))
    """
    for name, var in ds.data_vars.items():
        if var.dtype.kind not in "fc" or var.size == 0 or var.chunks is not None:   # lazy: checked as computed
            continue
        values = np.asarray(var.values)
        with np.errstate(invalid="ignore"):
            if var.dtype.kind == "c":
                inf = np.isinf(values.real) | np.isinf(values.imag)
                nan = np.isnan(values.real) | np.isnan(values.imag)
            else:
                inf = np.isinf(values)
                nan = np.isnan(values)
        bad = inf
        if name not in NAN_ALLOWED and nan.any():
            padded = [d for d in var.dims if d in _PADDED]
            if not padded:
                bad = inf | nan
            elif padded == ["point"]:
                mask = _present(ds, var)
                if mask is not None:
                    bad = inf | (nan & mask)
        if bad.any():
            index = tuple(int(i[0]) for i in np.nonzero(bad))
            kind = "inf" if inf[index] else "nan"
            why = ("beyond double precision (an amplitude, mass or frequency too large or too small for the model)"
                   if kind == "inf" else "undefined (a 0/0 or inf-inf: an amplitude, mass or frequency beyond "
                                         "double precision)")
            raise HarmonicError(f"{what}: {name!r} is {kind} at {_where(var, index)}: {why}")
