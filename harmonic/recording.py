"""A measured handle acceleration: :class:`Recording` (tri-axial or single-axis, evenly sampled).

A recording holds samples shaped (axis, time) at a constant ``rate`` [Hz], in
``m/s^2`` or ``g`` (standard gravity, 9.80665 m/s^2; converted whenever the
samples are used, never in place). It is frozen and validated when it is made:
finite samples (a NaN or an empty field is a gap, named by axis and time), a
positive rate, distinct axis names. :meth:`Recording.read` reads CSV/TSV, WAV and
NetCDF/zarr files (:mod:`harmonic.recordfiles`).

Large files are not loaded: a file over ``memory`` bytes (:data:`MEMORY`,
256 MiB; CSV: the text file's size, about 7 min of a 3-axis 10 kHz record;
WAV and NetCDF/zarr: the samples as float64, about 18 min) stays on disk and
every consumer reads it in pieces of :data:`PIECE` samples per axis (WAV: a
read-only memory map of the PCM data; CSV: the file parsed again in blocks of
whole lines on each pass, one piece ahead in a background thread; NetCDF/zarr:
lazy slices). The working memory of a pass over such a recording is a few
pieces, whatever the file's length: for :func:`harmonic.exposure` of a 3-axis
10 kHz CSV, 116-122 MB above the imports for 10 min (393 MB of text) and 156 MB
for 1 hour (2.4 GB; the allocator's share levels off after about 40 pieces).

What the Wh weighting needs of a recording (:func:`check_for_wh`): a rate above
twice the upper edge of the 1250 Hz one-third-octave band (:data:`MIN_RATE`,
2825 Hz) and a duration of at least one over the width of the 6.3 Hz band
(:data:`MIN_DURATION`, 0.687 s: one FFT line falls in that band).

Examples
--------
>>> import numpy as np
>>> t = np.arange(10_000) / 5000.0
>>> r = Recording(np.stack([np.sin(2 * np.pi * 80 * t), 0 * t, 0.1 * np.cos(2 * np.pi * 31.5 * t)]), 5000.0)
>>> r.axes, r.duration, r.shape
(('x', 'y', 'z'), 2.0, (3, 10000))
>>> Recording(np.array([0.0, np.nan, 1.0]), 1000.0)
Traceback (most recent call last):
...
harmonic.errors.HarmonicError: Recording: axis 'x' has a gap (NaN or inf) at sample 1 (t = 0.001 s)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import HarmonicError
from .samples import G, MEMORY, PIECE, UNITS, check_gaps, check_axes

__all__ = ["Recording", "check_for_wh", "band_edges", "G", "UNITS", "MEMORY", "PIECE", "MIN_RATE", "MIN_DURATION",
           "NOMINAL"]

#: Nominal one-third-octave centres of the hand-arm range 6.3-1250 Hz (ISO 266), band numbers 8..31.
NOMINAL = (6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0, 100.0, 125.0, 160.0, 200.0,
           250.0, 315.0, 400.0, 500.0, 630.0, 800.0, 1000.0, 1250.0)
_BANDS = np.arange(8, 32)


def band_edges(numbers=_BANDS):
    """``(lower, midband, upper)`` [Hz] of base-10 one-third-octave bands ``n`` (ISO 266 / IEC 61260).

    Midband ``10^(n/10)``, edges ``10^((n -+ 0.5)/10)`` Hz, as in
    :meth:`harmonic.RandomBands.third_octave` (adjacent bands share their edges
    bit for bit). The default bands are 6.3 Hz (n = 8) to 1250 Hz (n = 31).

    Examples
    --------
    >>> lo, mid, hi = band_edges([8, 31])
    >>> np.round(lo, 3).tolist(), np.round(hi, 1).tolist()
    ([5.623, 1122.018], [7.1, 1412.5])
    """
    n = np.asarray(numbers, dtype=float)
    return 10.0 ** ((n - 0.5) / 10.0), 10.0 ** (n / 10.0), 10.0 ** ((n + 0.5) / 10.0)


_LO, _MID, _HI = band_edges()
#: Lowest rate that resolves the 1250 Hz band: twice its upper edge [Hz].
MIN_RATE = 2.0 * float(_HI[-1])
#: Shortest record that resolves the 6.3 Hz band: one over its width [s].
MIN_DURATION = 1.0 / float(_HI[0] - _LO[0])


@dataclass(frozen=True)
class Recording:
    """An evenly sampled handle acceleration, shaped (axis, time).

    Parameters
    ----------
    samples : array_like, shape (axis, time) or (time,)
        The samples, in ``units``; a 1-D array is one axis. Copied (read-only
        float64); file-backed recordings of :meth:`read` keep their file instead.
    rate : float
        Sampling rate [Hz], > 0.
    axes : sequence of str, keyword-only
        Axis names, one per row; default ``("x", "y", "z")`` (as many as there are rows).
    quantity : {"acceleration"}, keyword-only
    units : {"m/s^2", "g"}, keyword-only
        Units of ``samples``; ``g`` is converted (x 9.80665) whenever they are used.
    name : str or None, keyword-only
        A label (the file name for :meth:`read`).

    Examples
    --------
    >>> r = Recording(np.ones(8) * 0.5, 100.0, units="g")
    >>> r.axes, float(next(r.pieces())[0, 0])
    (('x',), 4.903325)
    """

    samples: object
    rate: float
    axes: tuple | None = None
    quantity: str = "acceleration"
    units: str = "m/s^2"
    name: str | None = None
    source: object = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        r = self.rate
        if isinstance(r, (bool, np.bool_)) or not isinstance(r, (int, float, np.integer, np.floating)) \
                or not (math.isfinite(float(r)) and r > 0):
            raise HarmonicError(f"Recording.rate must be > 0 and finite Hz, got {r!r}")
        object.__setattr__(self, "rate", float(r))
        if self.quantity != "acceleration":
            raise HarmonicError(f"Recording.quantity must be 'acceleration', got {self.quantity!r}")
        if self.units not in UNITS:
            raise HarmonicError(f"Recording.units must be one of {', '.join(UNITS)}, got {self.units!r}")
        if self.source is not None:                                   # file-backed (Recording.read)
            object.__setattr__(self, "axes", check_axes(self.axes, self.source.n_axes, "Recording"))
            return
        given = self.samples
        try:
            own = isinstance(given, np.ndarray) and given.dtype == np.float64 and given.flags.owndata \
                and not given.flags.writeable                 # nobody can write it: kept without a copy
            x = given if own else np.array(given, dtype=float)
        except (TypeError, ValueError):
            raise HarmonicError(f"Recording.samples must be an array of numbers, got {type(self.samples).__name__}") \
                from None
        if x.ndim == 1:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] < 2 or x.shape[0] < 1:
            raise HarmonicError(f"Recording.samples must be shaped (axis, time) with at least 2 samples, "
                                f"got shape {x.shape}")
        axes = check_axes(self.axes, x.shape[0], "Recording")
        check_gaps(x, axes, self.rate, 0, self.name or "Recording")
        if x.flags.writeable:
            x.setflags(write=False)
        object.__setattr__(self, "samples", x)
        object.__setattr__(self, "axes", axes)

    @property
    def shape(self) -> tuple:
        """(axis, time)."""
        return tuple(self.source.shape) if self.source is not None else self.samples.shape

    @property
    def duration(self) -> float:
        """Length of the record, samples / rate [s]."""
        return self.shape[1] / self.rate

    @property
    def factor(self) -> float:
        """Factor from ``units`` to m/s^2."""
        return UNITS[self.units]

    @property
    def in_memory(self) -> bool:
        """True when the samples are held in memory (False: read from the file in pieces)."""
        return self.source is None

    def pieces(self, size: int = PIECE):
        """The samples in m/s^2 as float64 pieces (axis, <= size), in time order (read-only views or new arrays).

        Examples
        --------
        >>> [p.shape for p in Recording(np.zeros((2, 5)), 10.0).pieces(2)]
        [(2, 2), (2, 2), (2, 1)]
        """
        f = self.factor
        if self.source is not None:
            for p in self.source.pieces(size):
                yield p * f if f != 1.0 else p
            return
        for i in range(0, self.shape[1], size):
            yield self.samples[:, i:i + size] * f if f != 1.0 else self.samples[:, i:i + size]

    def tail(self, m: int) -> np.ndarray:
        """The last ``m`` samples in m/s^2, (axis, m) float64 (a file-backed recording reads only its end).

        Examples
        --------
        >>> Recording(np.arange(6.0), 10.0).tail(2).tolist()
        [[4.0, 5.0]]
        """
        if self.source is not None:                  # the source clamps m to its length
            return self.source.tail(max(1, int(m))) * self.factor
        m = max(1, min(int(m), self.shape[1]))
        return self.samples[:, self.shape[1] - m:] * self.factor

    def values(self) -> np.ndarray:
        """All samples in m/s^2, (axis, time) float64 (loads a file-backed recording whole: sized first)."""
        if self.source is None:
            return self.samples * self.factor
        from .limits import check_memory

        check_memory(8.0 * self.shape[0] * self.shape[1] * 2, what=f"recording {self.name!r} in memory",
                     hint="use a method that reads it in pieces")
        return np.concatenate(list(self.pieces(self.shape[1] if self.shape[1] > 0 else 1)), axis=1)

    def select(self, axis: str) -> "Recording":
        """The single-axis recording of ``axis`` (in memory).

        Examples
        --------
        >>> Recording(np.zeros((3, 4)), 10.0).select("y").axes
        ('y',)
        """
        if axis not in self.axes:
            raise HarmonicError(f"axis must be one of {', '.join(self.axes)}, got {axis!r}")
        i = self.axes.index(axis)
        return Recording(self.values()[i] if self.source is not None else self.samples[i],
                         self.rate, axes=(axis,), units="m/s^2" if self.source is not None else self.units,
                         name=self.name)

    def to_dataarray(self):
        """The recording as an ``xarray.DataArray`` (axis, time) in its units (what :meth:`read` reads back).

        Examples
        --------
        >>> Recording(np.zeros((3, 4)), 10.0).to_dataarray().dims
        ('axis', 'time')
        """
        import xarray as xr

        x = self.values() / self.factor if self.source is not None else self.samples
        return xr.DataArray(x, dims=("axis", "time"),
                            coords={"axis": ("axis", list(self.axes), {"long_name": "Axis"}),
                                    "time": ("time", np.arange(x.shape[1]) / self.rate,
                                             {"long_name": "Time", "units": "s"})},
                            name="acceleration",
                            attrs={"long_name": "Handle acceleration", "units": self.units,
                                   "sampling_rate": self.rate, "sampling_rate_units": "Hz",
                                   **({"recording": self.name} if self.name else {})})

    @classmethod
    def read(cls, path, *, rate: float | None = None, columns=None, units: str | None = None,
             scale: float | None = None, memory: int = MEMORY, allow_clipped: bool = False) -> "Recording":
        """Read a recording from CSV/TSV, WAV, NetCDF (``.nc``) or zarr (``.zarr``).

        Parameters
        ----------
        path : str or path-like
        rate : float or None, keyword-only
            Sampling rate [Hz]. CSV: needed when there is no time column (a column
            named ``t`` or ``time``, optionally with a unit such as ``time_s``);
            with one, the rate comes from it (checked to be evenly spaced: every step
            within 1 % of the median step). WAV and NetCDF carry their own.
        columns : sequence of str or None, keyword-only
            CSV: the axis columns (default: the columns named ``x``, ``y``, ``z``,
            case-insensitive, else every column but the time); their names become the
            axes. WAV: one axis name per channel. NetCDF/zarr: the variable to read.
        units : {"m/s^2", "g"} or None, keyword-only
            Units of the values (default: the file's ``units`` attribute for NetCDF,
            else m/s^2).
        scale : float or None, keyword-only
            A calibration factor on every value (WAV: m/s^2 per count; needed for
            integer PCM). Applied with the units.
        memory : int, keyword-only
            Files larger than this [bytes] (CSV: the file; WAV, NetCDF: the samples
            as float64) are read in pieces on every use.
        allow_clipped : bool, keyword-only
            WAV: accept runs of samples at the integer full scale (clipping is an
            error by default).

        Examples
        --------
        >>> import tempfile, os
        >>> p = os.path.join(tempfile.mkdtemp(), "r.csv")
        >>> _ = open(p, "w").write("time,x,y,z\\n0,1,2,3\\n0.001,1,2,3\\n0.002,1,2,3\\n")
        >>> r = Recording.read(p)
        >>> r.rate, r.axes, r.shape
        (1000.0, ('x', 'y', 'z'), (3, 3))
        """
        from .recordfiles import read

        return read(cls, path, rate=rate, columns=columns, units=units, scale=scale, memory=memory,
                    allow_clipped=allow_clipped)

    @property
    def label(self) -> str:
        return f"recording {self.name or ''} {self.shape[0]} axes, {self.duration:g} s at {self.rate:g} Hz".replace(
            "  ", " ")


def check_for_wh(recording: Recording, *, length: bool = True) -> None:
    """One-line HarmonicError if the rate or (``length=True``) the length cannot resolve the 6.3-1250 Hz bands.

    ``length=False`` checks the rate only: a pass over a file-backed CSV learns
    its length, and the length is checked after it.

    Examples
    --------
    >>> check_for_wh(Recording(np.zeros(2000), 2000.0))
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: Recording: rate 2000 Hz is too low for the 1250 Hz band (its upper edge 1412.5 Hz needs a rate >= 2825 Hz)
    """
    who = f"Recording {recording.name!r}" if recording.name else "Recording"
    if recording.rate < MIN_RATE:
        raise HarmonicError(f"{who}: rate {recording.rate:g} Hz is too low for the 1250 Hz band (its upper edge "
                            f"{_HI[-1]:.1f} Hz needs a rate >= {MIN_RATE:.0f} Hz)")
    if length and recording.duration < MIN_DURATION:
        raise HarmonicError(f"{who}: {recording.duration:g} s is too short for the 6.3 Hz band (it needs >= "
                            f"{MIN_DURATION:.3f} s: one over the band's width {_HI[0] - _LO[0]:.3f} Hz)")
