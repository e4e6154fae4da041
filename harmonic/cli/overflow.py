"""An amplitude too large for double precision, told apart from an undamped resonance.

Every result of harmonic is linear in the excitation's amplitude ``F`` or a power of
it: displacements and velocities grow as ``F``, powers as ``F^2``, impedances not at
all. A run that is not finite at ``--force 1e200`` may be a resonance (no damping at
one of the frequencies: not finite at any amplitude) or an overflow (finite at 1 N,
past the largest double ``1.8e308`` at 1e200 N). :func:`blame_overflow` tells them
apart on the error path only, by the same computation at 1 and 2 units: each result
``x`` grows as ``F^p`` with ``p = log2(|x(2)| / |x(1)|)``, so it and its square
(which mean squares and RMS values form on the way) stay finite below

    F_max = min over x of (DBL_MAX / max|x(1)|) ** (1 / (2 p)),

and the limit stated is a tenth of it (over a window, products of four amplitudes
with larger weights than the results' squares are formed on the way).

Examples
--------
>>> import numpy as np, xarray as xr
>>> def probe(a):            # a power 10 W at 1 N: grows as a^2
...     return xr.Dataset({"total": ("frequency", np.array([10.0 * a * a]))})
>>> f"{amplitude_limit(probe):.2g}"          # (1.8e308 / 10) ** (1 / 4)
'6.5e+76'
"""

from __future__ import annotations

import math
import sys
from typing import Callable

import numpy as np

from ..errors import HarmonicError

__all__ = ["blame_overflow", "amplitude_limit", "amplitude_of", "sweep_overflow", "respond_overflow", "DBL_MAX"]

#: The largest finite double.
DBL_MAX = sys.float_info.max


def _largest(ds) -> dict:
    """name -> largest magnitude of each numeric data variable of ``ds`` (NaN padding ignored)."""
    out = {}
    for name, var in ds.data_vars.items():
        a = np.asarray(var.values)
        if a.dtype.kind in "fc" and a.size:
            with np.errstate(invalid="ignore"):
                finite = np.abs(a[~np.isnan(a)])
            out[name] = float(finite.max()) if finite.size else 0.0
    return out


def amplitude_limit(probe: Callable) -> float:
    """Largest amplitude below which every result of ``probe`` and its square stay finite.

    Parameters
    ----------
    probe : callable
        ``probe(a)``: the computation's Dataset at amplitude ``a`` (in the flag's unit);
        it raises :class:`HarmonicError` if the response is not finite.

    Returns
    -------
    float
        ``min over x of (DBL_MAX / max|x(1)|) ** (1 / (2 p_x))`` over the results that grow
        (``p_x = round(log2(max|x(2)| / max|x(1)|)) > 0``); inf if none grows.
    """
    with np.errstate(all="ignore"):
        one, two = _largest(probe(1.0)), _largest(probe(2.0))
    limit = math.inf
    for name, m1 in one.items():
        m2 = two.get(name, 0.0)
        if not (m1 > 0 and math.isfinite(m1) and m2 > 0 and math.isfinite(m2)):
            continue
        p = round(math.log2(m2 / m1))
        if p > 0:
            limit = min(limit, math.exp((math.log(DBL_MAX) - math.log(m1)) / (2 * p)))   # DBL_MAX / m1 may overflow
    return limit


def blame_overflow(call: Callable, *, flag: str, value: float | None, unit: str, probe: Callable):
    """``call()``; if its result is not finite but ``probe(1)`` is, a one-line error naming the overflow.

    Parameters
    ----------
    call : callable
        The run (no arguments).
    flag : str
        The option that set the amplitude, for the message (``"--force"``, ``"--sine amplitude"``).
    value : float or None
        The amplitude given; None or at most 1: the run's own error stands.
    unit : str
        The amplitude's unit (``"N"``, ``"m/s^2"``).
    probe : callable
        ``probe(a)``: the same computation at amplitude ``a`` (cheap enough to run twice on
        the error path), as for :func:`amplitude_limit`.

    Raises
    ------
    HarmonicError
        The run's own error (a resonance: not finite at 1 unit either, or another cause), or
        ``"--force 1e+200 N: the result overflows double precision ..."`` with the limit.
    """
    try:
        return call()
    except HarmonicError as error:
        if value is None or not abs(value) > 1.0:
            raise
        original = error
    try:
        limit = amplitude_limit(probe)
    except HarmonicError:
        raise original from None                  # not finite at 1 unit either: the resonance the error names
    limit /= 10.0                                 # the window measure's intermediates: products of four amplitudes
    if not abs(value) > limit:
        raise original                            # below the limit: another cause
    raise HarmonicError(f"{flag} {value:.6g} {unit}: the result overflows double precision (the largest double is "
                        f"{DBL_MAX:.2g}; results grow as the amplitude or its square, and every result and its "
                        f"square stay finite below about {limit:.1g} {unit.split()[0]} here): not a resonance, the "
                        f"response is finite at 1 {unit.split()[0]}; give a smaller {flag.split('=')[0]} "
                        "(powers scale as its square)") from None


def amplitude_of(args) -> dict:
    """``flag``, ``value``, ``unit`` and ``kw`` (a -> the library keywords) of ``--force`` / ``--acceleration``."""
    acceleration = getattr(args, "acceleration", None)
    if acceleration is not None:
        return dict(flag="--acceleration", value=acceleration, unit="m/s^2 peak", kw=lambda a: {"acceleration": a})
    return dict(flag="--force", value=args.force, unit="N peak", kw=lambda a: {"force": a})


def sweep_overflow(call: Callable, args, models, f):
    """:func:`blame_overflow` of a run excited by ``--force`` or ``--acceleration``, probed by a steady or window
    sweep of ``models`` at ``f`` (the nominal models of a study)."""
    from ..sweep import sweep

    a = amplitude_of(args)
    kw = a.pop("kw")
    window = getattr(args, "window", None)
    return blame_overflow(call, **a, probe=lambda x: sweep(models, f, window=window, **kw(x)))


def respond_overflow(call: Callable, exc, respond_at: Callable):
    """:func:`blame_overflow` of ``harmonic respond`` for a ``--sine`` or ``--pulses`` excitation ``exc``.

    ``respond_at(e)`` runs the command's respond on excitation ``e``; the probe scales the
    sine's amplitude (peak or rms, as given) or the pulses' peak to 1 and 2.
    """
    import dataclasses

    from ..excitation import PulseTrain, Sine

    if not isinstance(exc, (Sine, PulseTrain)):
        return call()                             # bands, files, several excitations: the run's own error
    unit = "N" if exc.quantity == "force" else "m/s^2"
    if isinstance(exc, Sine):
        key = "rms" if exc.rms is not None else "amplitude"
        flag, basis = "--sine amplitude", ("rms" if key == "rms" else "peak")
    else:
        key, flag, basis = "peak", "--pulses peak", "peak"
    return blame_overflow(call, flag=flag, value=getattr(exc, key), unit=f"{unit} {basis}",
                          probe=lambda a: respond_at(dataclasses.replace(exc, **{key: a})))
