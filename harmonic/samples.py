"""What valid recorded samples are: units, piece sizes, axis names, gaps (shared by the recording and its readers).

Examples
--------
>>> import numpy as np
>>> check_gaps(np.array([[0.0, 1.0, np.inf]]), ("z",), 100.0, 0, "r.csv")
Traceback (most recent call last):
...
harmonic.errors.HarmonicError: r.csv: axis 'z' has a gap (NaN or inf) at sample 2 (t = 0.02 s)
"""

from __future__ import annotations

import numpy as np

from .errors import HarmonicError

__all__ = ["G", "UNITS", "MEMORY", "PIECE", "check_axes", "check_gaps"]

#: Standard gravity [m/s^2] (the unit ``g``).
G = 9.80665
#: Units a recording may be in, with their factor to m/s^2.
UNITS = {"m/s^2": 1.0, "g": G}
#: Files whose samples as float64 exceed this many bytes are read in pieces on every pass [bytes].
MEMORY = 256 * 2**20
#: Samples per axis in one piece of a pass.
PIECE = 2**18
def check_axes(axes, count: int, where: str) -> tuple:
    """Axis names: the given ones checked (distinct, non-empty, one per row) or x, y, z for up to 3 rows.

    Examples
    --------
    >>> check_axes(None, 2, "r")
    ('x', 'y')
    """
    if axes is None:
        if count > 3:
            raise HarmonicError(f"{where}: {count} axes need names (axes=...), got none")
        return ("x", "y", "z")[:count]
    if isinstance(axes, str):
        axes = (axes,)
    axes = tuple(axes)
    if len(axes) != count or not all(isinstance(a, str) and a for a in axes) or len(set(axes)) != count:
        raise HarmonicError(f"{where}: axes must be {count} distinct non-empty names, got {axes!r}")
    return axes


def _first_gap(x: np.ndarray):
    """``(axis row, sample)`` of the first non-finite value of (axis, time) ``x``, or None."""
    bad = ~np.isfinite(x)
    if not bad.any():
        return None
    rows, cols = np.nonzero(bad)
    i = int(np.argmin(cols))
    return int(rows[i]), int(cols[i])


def check_gaps(x: np.ndarray, axes, rate: float, start: int, where: str) -> None:
    """One-line HarmonicError at the first NaN/inf of the piece ``x`` (axis, m) that starts at sample ``start``."""
    gap = _first_gap(x)
    if gap is not None:
        a, n = gap
        n += start
        raise HarmonicError(f"{where}: axis {axes[a]!r} has a gap (NaN or inf) at sample {n} (t = {n / rate:g} s)")
