"""Excitations of the drive point: sine, periodic, pulse trains, stationary random bands.

Every excitation is a frozen dataclass, validated when it is made, with
``quantity="force"`` (a force on the drive point [N]) or ``"acceleration"`` (a
prescribed drive-point acceleration [m/s^2], :doc:`/guide/excitations`). The convention is
that of the displacement: a harmonic is ``Im(X e^{i w t})``.

- :class:`Sine`: ``F(t) = A sin(2 pi f t)``, today's case.
- :class:`Periodic`: ``F(t) = mean + sum_k Im(F_k e^{i k w0 t})``, ``w0 = 2 pi f0``;
  :meth:`Periodic.from_samples` takes one period of a measured waveform.
- :class:`PulseTrain`: pulses of one shape starting at ``t = 0`` and every
  ``1 / rate`` after; :func:`harmonic.respond` solves it exactly piece by piece
  (:meth:`PulseTrain.forcing`); its harmonics, the analytic Fourier series
  (:meth:`PulseTrain.coefficients`), make its spectrum and :meth:`PulseTrain.to_periodic`.
- :class:`RandomBands`: a stationary zero-mean Gaussian force (or acceleration)
  whose one-sided PSD is constant on each band ``(f_lo, f_hi, S)``.

Fourier series of one period: with ``T = 1 / f0``, ``F_k = (2 i / T) int_0^T F(t)
e^{-i k w0 t} dt`` and ``mean = (1 / T) int_0^T F(t) dt`` (so that
``F(t) = mean + sum_k Im(F_k e^{i k w0 t})``). For a pulse of width ``w``, peak
``P``, duty ``d = w / T`` and ``phi_k = 2 pi k d``, the integral is
``P w e^{-i phi/2} S(phi)``, so ``F_k = 2 i P d e^{-i phi_k / 2} S(phi_k)`` with

- rectangular (``P`` on ``[0, w)``): ``S = sinc(phi / 2)``;
- half-sine (``P sin(pi t / w)`` on ``[0, w)``): ``S = pi / (pi + phi) * sinc((pi - phi) / 2)``;
- triangular (``P (1 - |2 t / w - 1|)`` on ``[0, w)``): ``S = sinc(phi / 4)^2 / 2``;

where ``sinc(x) = sin(x) / x``; the mean is ``P d S(0)``: ``P d``, ``2 P d / pi``,
``P d / 2``. The mean of a periodic force is the static feed force (excluded from
the vibration by default, see :func:`harmonic.respond`).

One scalar parameter of an excitation (the fields in ``PARAMETERS``) may be a
1-D array: :func:`harmonic.respond` makes it a dimension.

Examples
--------
>>> p = PulseTrain(peak=500.0, rate=30.0, width=4e-3)
>>> p.harmonics, round(p.mean, 3)
(60, 38.197)
>>> k, F = p.coefficients()
>>> k[:3].tolist(), [round(float(abs(x)), 2) for x in F[:3]]
([1, 2, 3], [75.37, 72.36, 67.54])
>>> [round(x, 3) for x in RandomBands.third_octave([16, 20, 25], [10.0, 10.0, 10.0]).bands[0]]
[14.125, 17.783, 27.342]
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .errors import HarmonicError

__all__ = ["Sine", "Periodic", "PulseTrain", "RandomBands", "QUANTITIES", "SHAPES", "UNITS", "expand",
           "MAX_HARMONICS_BYTES", "TRUNCATION", "MAX_AUTO_HARMONICS"]

#: What an excitation prescribes on the drive point.
QUANTITIES = ("force", "acceleration")
#: Units of each quantity (amplitudes; PSDs are in these squared per Hz).
UNITS = {"force": "N", "acceleration": "m/s^2"}
#: Pulse shapes of :class:`PulseTrain`.
SHAPES = ("half-sine", "rectangular", "triangular")
#: Working memory per harmonic and point assumed by the size check of :class:`PulseTrain` and :class:`Periodic` [bytes].
MAX_HARMONICS_BYTES = 512
#: Stated tolerance of a harmonic sum chosen automatically: the mean square of the harmonics left out, relative
#: to the waveform's (dynamic) mean square. Above it, a one-line :class:`~harmonic.errors.HarmonicWarning`.
TRUNCATION = 1e-10
#: Most harmonics an automatic harmonic sum takes (a prescribed-acceleration pulse train, ``from_samples``).
MAX_AUTO_HARMONICS = 2 ** 14


def _warn(message: str) -> None:
    import warnings

    from .errors import HarmonicWarning

    warnings.warn(message, HarmonicWarning, stacklevel=3)


def _fmt(x: float) -> str:
    return f"{x:g}"


def _scalar(value, name: str, *, positive: bool = False, nonneg: bool = False, allow_array: bool = True):
    """A finite float, or (``allow_array``) a tuple of finite floats from a 1-D array; one-line errors."""
    if isinstance(value, (bool, np.bool_)) or isinstance(value, str):
        raise HarmonicError(f"{name} must be a number, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise HarmonicError(f"{name} must be a number, got {value!r}") from None
    if arr.ndim > 1 or (arr.ndim == 1 and not allow_array) or arr.size == 0:
        raise HarmonicError(f"{name} must be a number{' or a 1-D array' if allow_array else ''}, "
                            f"got shape {arr.shape}")
    flat = arr.ravel()
    for x in flat:
        ok = math.isfinite(x) and (x > 0 if positive else x >= 0 if nonneg else True)
        if not ok:
            cond = " > 0 and" if positive else " >= 0 and" if nonneg else ""
            raise HarmonicError(f"{name} must be{cond} finite, got {float(x)!r}")
    if arr.ndim == 0:
        return float(arr)
    return tuple(float(x) for x in flat) if flat.size > 1 else float(flat[0])


def _quantity(q) -> str:
    if q not in QUANTITIES:
        raise HarmonicError(f"quantity must be one of {', '.join(QUANTITIES)}, got {q!r}")
    return q


def _values(x) -> np.ndarray:
    return np.atleast_1d(np.asarray(x, dtype=float))


def _arrays(obj) -> list[str]:
    return [name for name in obj.PARAMETERS if isinstance(getattr(obj, name), tuple)]


def _one_array(obj) -> None:
    arrays = _arrays(obj)
    if len(arrays) > 1:
        raise HarmonicError(f"{type(obj).__name__}: only one parameter may be an array, got "
                            f"{', '.join(arrays)}")


def _check_size(harmonics: int, what: str) -> None:
    from .limits import check_memory

    check_memory(float(harmonics) * MAX_HARMONICS_BYTES, what=f"{what} with {harmonics} harmonics",
                 hint="ask for fewer harmonics")


@dataclass(frozen=True)
class Sine:
    """A sine on the drive point: ``A sin(2 pi f t)``, its amplitude given as a peak or an rms value.

    Parameters
    ----------
    frequency : float or 1-D array
        f [Hz], > 0.
    amplitude : float or 1-D array, optional
        A, the peak amplitude: force [N] or acceleration [m/s^2], > 0. For an
        acceleration the force at each frequency is ``A / |w^2 H_dd|``.
    quantity : {"force", "acceleration"}
    rms : float or 1-D array, keyword-only, optional
        The rms value instead, > 0: ``A = sqrt(2) rms`` (ISO 5349 and shaker practice
        give accelerations as rms). Give ``amplitude`` or ``rms``, not both; neither
        gives the paper's force, 200 N peak.

    Examples
    --------
    >>> Sine(16.0, 200.0).label
    'sine 16 Hz, 200 N peak'
    >>> s = Sine(16.0, rms=10.0, quantity="acceleration")
    >>> s.label, round(s.peak, 4)
    ('sine 16 Hz, 10 m/s^2 rms', 14.1421)
    >>> Sine(16.0, 200.0, rms=141.0)
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: Sine: give amplitude (peak) or rms, not both (amplitude 200, rms 141)
    >>> Sine(0.0, 200.0)
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: Sine.frequency must be > 0 and finite, got 0.0
    """

    frequency: float
    amplitude: float | None = None
    quantity: str = "force"
    rms: float | None = field(default=None, kw_only=True)

    PARAMETERS = ("frequency", "amplitude", "rms")
    UNITS_OF = {"frequency": "Hz"}

    def __post_init__(self):
        object.__setattr__(self, "frequency", _scalar(self.frequency, "Sine.frequency", positive=True))
        if self.amplitude is not None and self.rms is not None:
            given = all(isinstance(x, (int, float)) for x in (self.amplitude, self.rms))
            raise HarmonicError("Sine: give amplitude (peak) or rms, not both" +
                                (f" (amplitude {self.amplitude:g}, rms {self.rms:g})" if given else ""))
        if self.rms is not None:
            object.__setattr__(self, "rms", _scalar(self.rms, "Sine.rms", positive=True))
        else:
            object.__setattr__(self, "amplitude", _scalar(200.0 if self.amplitude is None else self.amplitude,
                                                          "Sine.amplitude", positive=True))
        _quantity(self.quantity)
        _one_array(self)

    @property
    def peak(self):
        """The peak amplitude A [N or m/s^2] (``sqrt(2) rms`` where the rms was given)."""
        if self.rms is None:
            return self.amplitude
        if isinstance(self.rms, tuple):
            return tuple(math.sqrt(2.0) * x for x in self.rms)
        return math.sqrt(2.0) * self.rms

    @property
    def fundamental(self) -> float:
        """The frequency [Hz]."""
        return self.frequency

    @property
    def mean(self) -> float:
        return 0.0

    def coefficients(self):
        """``(k, F_k)``: ``([1], [A])`` (``A sin(wt) = Im(A e^{iwt})``, A the peak)."""
        return np.array([1]), np.array([complex(self.peak)])

    @property
    def label(self) -> str:
        value, basis = (self.amplitude, "peak") if self.rms is None else (self.rms, "rms")
        return f"sine {_fmt(self.frequency)} Hz, {_fmt(value)} {UNITS[self.quantity]} {basis}"


@dataclass(frozen=True)
class Periodic:
    """A periodic excitation ``mean + sum_k Im(F_k e^{i k w0 t})``, ``w0 = 2 pi fundamental``.

    Parameters
    ----------
    fundamental : float or 1-D array
        f0 [Hz], > 0.
    harmonics : mapping of int to complex, or sequence of complex
        ``{k: F_k}`` for k >= 1 (a sequence gives k = 1, 2, ...), in N or m/s^2.
        Stored as the dense tuple ``(F_1, ..., F_H)`` (zeros filled in).
    mean : float or 1-D array
        The constant part [N] (the static feed force). Must be 0 for an acceleration.
    quantity : {"force", "acceleration"}
        For an acceleration, each harmonic's complex force is chosen so that the
        drive-point acceleration harmonic equals ``F_k`` (here an acceleration).

    Examples
    --------
    >>> p = Periodic(30.0, {1: 100.0, 3: 20j})
    >>> p.harmonics, p.label
    (((100+0j), 0j, 20j), 'periodic 30 Hz, H=3, 72.11 N rms')
    """

    fundamental: float
    harmonics: tuple
    mean: float = 0.0
    quantity: str = "force"

    PARAMETERS = ("fundamental", "mean")
    UNITS_OF = {"fundamental": "Hz"}

    def __post_init__(self):
        object.__setattr__(self, "fundamental", _scalar(self.fundamental, "Periodic.fundamental", positive=True))
        object.__setattr__(self, "mean", _scalar(self.mean, "Periodic.mean"))
        _quantity(self.quantity)
        h = self.harmonics
        if isinstance(h, Mapping):
            keys = list(h)
            for k in keys:
                if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)) or k < 1:
                    raise HarmonicError(f"Periodic.harmonics: keys must be whole numbers >= 1, got {k!r}")
            if not keys:
                raise HarmonicError("Periodic.harmonics must give at least one harmonic, got {}")
            H = int(max(keys))
            _check_size(H, "Periodic")
            dense = [0j] * H
            for k, v in h.items():
                dense[int(k) - 1] = v
        elif isinstance(h, (str, bytes)) or not hasattr(h, "__len__"):
            raise HarmonicError(f"Periodic.harmonics must be a mapping {{k: F_k}} or a sequence, got {h!r}")
        else:
            dense = list(np.asarray(h).ravel()) if isinstance(h, np.ndarray) else list(h)
            if not dense:
                raise HarmonicError("Periodic.harmonics must give at least one harmonic, got an empty sequence")
            _check_size(len(dense), "Periodic")
        out = []
        for i, v in enumerate(dense, start=1):
            try:
                c = complex(v)
            except (TypeError, ValueError):
                raise HarmonicError(f"Periodic.harmonics[{i}] must be a (complex) number, got {v!r}") from None
            if not (math.isfinite(c.real) and math.isfinite(c.imag)):
                raise HarmonicError(f"Periodic.harmonics[{i}] must be finite, got {c!r}")
            out.append(c)
        object.__setattr__(self, "harmonics", tuple(out))
        if self.quantity == "acceleration" and np.any(_values(self.mean) != 0):
            raise HarmonicError(f"Periodic.mean must be 0 for a periodic acceleration (a steady motion has no "
                                f"mean acceleration), got {self.mean!r}")
        _one_array(self)

    def coefficients(self):
        """``(k, F_k)``: harmonic numbers (H,) int and complex amplitudes (H,)."""
        F = np.array(self.harmonics, dtype=complex)
        return np.arange(1, F.size + 1), F

    @property
    def label(self) -> str:
        rms = math.sqrt(sum(abs(c) ** 2 for c in self.harmonics) / 2.0)
        f0 = self.fundamental if not isinstance(self.fundamental, tuple) else self.fundamental[0]
        return f"periodic {_fmt(f0)} Hz, H={len(self.harmonics)}, {rms:.4g} {UNITS[self.quantity]} rms"

    @classmethod
    def from_samples(cls, samples, fundamental: float, *, harmonics: int | None = None,
                     quantity: str = "force") -> "Periodic":
        """The Periodic of one period of a sampled waveform, ``x_n = x(n T / N)``, n = 0 .. N-1.

        ``F_k = 2 i c_k / N`` and ``mean = c_0 / N`` with ``c = rfft(x)`` (the
        discrete form of the module's Fourier integral; exact for a trigonometric
        polynomial of degree < N/2). ``harmonics`` must be < N/2; None (the default):
        the fewest that leave out at most :data:`TRUNCATION` of the dynamic mean
        square, and a one-line :class:`~harmonic.errors.HarmonicWarning` where even
        all of them below N/2 leave more (the truncation estimate: the mean square of
        the upper half of the harmonics kept, a spectrum that has not decayed by
        N/2). For an acceleration the mean (a sensor offset; a steady motion has none)
        is dropped.

        Examples
        --------
        >>> t = np.arange(64) / 64
        >>> p = Periodic.from_samples(5.0 + 3.0 * np.sin(2 * np.pi * t) + np.cos(4 * np.pi * t), 10.0, harmonics=3)
        >>> round(p.mean, 12), [complex(round(c.real, 12), round(c.imag, 12)) + 0 for c in p.harmonics]
        (5.0, [(3+0j), 1j, 0j])
        """
        x = np.asarray(samples, dtype=float)
        if x.ndim != 1 or x.size < 3 or not np.all(np.isfinite(x)):
            raise HarmonicError(f"samples must be a 1-D array of at least 3 finite values, got shape {x.shape}")
        if harmonics is None:
            harmonics = _auto_harmonics(np.abs(np.fft.rfft(x)[1:(x.size + 1) // 2]) ** 2, "Periodic.from_samples")
        if isinstance(harmonics, (bool, np.bool_)) or not isinstance(harmonics, (int, np.integer)) \
                or not 1 <= harmonics < x.size / 2:
            raise HarmonicError(f"harmonics must be a whole number from 1 to below half the number of samples "
                                f"({x.size}), got {harmonics!r}")
        c = np.fft.rfft(x)
        F = 2j * c[1:harmonics + 1] / x.size
        mean = float(c[0].real / x.size)
        return cls(fundamental, tuple(F.tolist()), mean=0.0 if quantity == "acceleration" else mean,
                   quantity=quantity)


def _auto_harmonics(power, what: str, *, total=None) -> int:
    """Fewest harmonics H with ``sum_{k > H} |F_k|^2 <= TRUNCATION sum |F_k|^2``; warns where none suffice.

    ``power``: ``|F_k|^2`` (K,) for k = 1..K; ``total``: the exact ``sum_k |F_k|^2`` when known (else the sum
    of ``power``, and the estimate of the truncation at K is the upper half's share).
    """
    power = np.asarray(power, dtype=float)
    if power.size == 0:
        return 1
    whole = float(power.sum()) if total is None else float(total)
    if whole <= 0:
        return 1
    tail = whole - np.cumsum(power)                                   # left out after k = 1..K
    ok = np.flatnonzero(tail <= TRUNCATION * whole)
    if total is None:
        estimate = float(power[power.size // 2:].sum()) / whole
        if estimate > TRUNCATION:
            _warn(f"{what}: the harmonic sum of {power.size} harmonics leaves an estimated {estimate:.1e} of the "
                  f"mean square (tolerance {TRUNCATION:g}); sample the waveform finer")
            return int(power.size)
        return int(ok[0]) + 1 if ok.size else int(power.size)
    if ok.size:
        return int(ok[0]) + 1
    _warn(f"{what}: the harmonic sum of {power.size} harmonics leaves {float(tail[-1]) / whole:.1e} of the mean "
          f"square (tolerance {TRUNCATION:g})")
    return int(power.size)


def _pulse_shape(phi: np.ndarray, shape: str) -> np.ndarray:
    """``S(phi)`` of the module docstring (sinc(x) = sin x / x)."""
    sinc = lambda x: np.sinc(x / np.pi)  # noqa: E731  (numpy's sinc is sin(pi x)/(pi x))
    if shape == "rectangular":
        return sinc(phi / 2.0)
    if shape == "half-sine":
        return np.pi / (np.pi + phi) * sinc((np.pi - phi) / 2.0)
    return 0.5 * sinc(phi / 4.0) ** 2


_SHAPE_MEAN = {"rectangular": 1.0, "half-sine": 2.0 / math.pi, "triangular": 0.5}
_SHAPE_SQUARE = {"rectangular": 1.0, "half-sine": 0.5, "triangular": 1.0 / 3.0}     # mean of shape^2 over a pulse


@dataclass(frozen=True)
class PulseTrain:
    """A train of pulses at ``rate`` per second, each starting at ``t = n / rate``: a :class:`Periodic`.

    Parameters
    ----------
    peak : float or 1-D array
        Peak value P of a pulse [N or m/s^2], > 0.
    rate : float or 1-D array
        Blow rate [Hz] (the fundamental), > 0.
    width : float or 1-D array
        Pulse width w [s], 0 < w < 1 / rate.
    shape : {"half-sine", "rectangular", "triangular"}
        ``P sin(pi t / w)``, ``P``, or ``P (1 - |2 t / w - 1|)`` on ``[0, w)``; zero
        to ``1 / rate``.
    harmonics : int
        H, the harmonics of the spectrum outputs and of :meth:`to_periodic`, >= 1. Not a
        truncation: the response to a force pulse train is exact; for an acceleration the
        harmonic sum takes as many as :data:`TRUNCATION` needs (:meth:`harmonic_sum`).
    quantity : {"force", "acceleration"}
        An acceleration pulse train has its mean removed (a steady motion has no
        mean acceleration): the prescribed waveform is the pulses less their mean.

    Examples
    --------
    >>> PulseTrain(500.0, 30.0, 4e-3).label
    'half-sine pulses 500 N, 30 Hz, 4 ms'
    >>> PulseTrain(500.0, 30.0, 0.04)
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: PulseTrain.width must be below 1 / rate (0.0333333 s), got 0.04
    """

    peak: float
    rate: float
    width: float
    shape: str = "half-sine"
    harmonics: int = 60
    quantity: str = "force"

    PARAMETERS = ("peak", "rate", "width")
    UNITS_OF = {"rate": "Hz", "width": "s"}

    def __post_init__(self):
        for name in self.PARAMETERS:
            object.__setattr__(self, name, _scalar(getattr(self, name), f"PulseTrain.{name}", positive=True))
        if self.shape not in SHAPES:
            raise HarmonicError(f"PulseTrain.shape must be one of {', '.join(SHAPES)}, got {self.shape!r}")
        h = self.harmonics
        if isinstance(h, (bool, np.bool_)) or not isinstance(h, (int, np.integer)) or h < 1:
            raise HarmonicError(f"PulseTrain.harmonics must be a whole number >= 1, got {h!r}")
        object.__setattr__(self, "harmonics", int(h))
        _check_size(self.harmonics, "PulseTrain")
        _quantity(self.quantity)
        _one_array(self)
        rate, width = _values(self.rate), _values(self.width)
        rate, width = np.broadcast_arrays(rate, width)
        bad = width >= 1.0 / rate
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise HarmonicError(f"PulseTrain.width must be below 1 / rate ({1.0 / rate[i]:g} s), "
                                f"got {float(width[i]):g}")

    @property
    def fundamental(self):
        """The blow rate [Hz]."""
        return self.rate

    @property
    def mean(self) -> float:
        """``P d S(0)`` [N]: ``P d``, ``2 P d / pi`` or ``P d / 2`` (0 for an acceleration)."""
        if self.quantity == "acceleration":
            return 0.0
        return float(self.peak * self.width * self.rate * _SHAPE_MEAN[self.shape])

    def coefficients(self):
        """``(k, F_k)``, k = 1 .. H: ``F_k = 2 i P d e^{-i phi_k / 2} S(phi_k)``, ``phi_k = 2 pi k d``.

        Examples
        --------
        The rectangular pulse of half the period: only odd harmonics,
        ``|F_k| = 2 P / (pi k)``:

        >>> k, F = PulseTrain(1.0, 1.0, 0.5, shape="rectangular", harmonics=4).coefficients()
        >>> np.round(np.abs(F) * np.pi / 2, 12).tolist()
        [1.0, 0.0, 0.333333333333, 0.0]
        """
        k = np.arange(1, self.harmonics + 1)
        d = self.width * self.rate
        phi = 2.0 * np.pi * k * d
        F = 2j * self.peak * d * np.exp(-0.5j * phi) * _pulse_shape(phi, self.shape)
        return k, F

    @property
    def dynamic_mean_square(self) -> float:
        """Mean square of the pulses less their mean, ``P^2 d kappa - (P d S(0))^2`` (kappa: 1, 1/2, 1/3) [N^2]."""
        d = self.width * self.rate
        return float(self.peak ** 2 * (d * _SHAPE_SQUARE[self.shape] - (d * _SHAPE_MEAN[self.shape]) ** 2))

    def harmonic_sum(self) -> Periodic:
        """The train as a harmonic sum to :data:`TRUNCATION` of its dynamic mean square (H automatic, at most
        :data:`MAX_AUTO_HARMONICS`; a one-line warning where that is not enough). Used for a prescribed
        acceleration, whose response :func:`harmonic.respond` sums over harmonics.

        Examples
        --------
        >>> p = PulseTrain(5.0, 30.0, 4e-3, quantity="acceleration")
        >>> q = p.harmonic_sum()
        >>> bool(1 - sum(abs(c) ** 2 for c in q.harmonics) / 2 / p.dynamic_mean_square <= 1e-10), len(q.harmonics) > 60
        (True, True)
        """
        H = min(MAX_AUTO_HARMONICS, max(self.harmonics, 1))
        while True:
            k, F = dataclasses.replace(self, harmonics=H).coefficients()
            power = np.abs(F) ** 2 / 2.0
            tail = self.dynamic_mean_square - float(power.sum())
            if tail <= TRUNCATION * self.dynamic_mean_square or H >= MAX_AUTO_HARMONICS:
                break
            H = min(MAX_AUTO_HARMONICS, 2 * H)
        H = _auto_harmonics(power, f"{self.label} (acceleration)", total=self.dynamic_mean_square)
        return dataclasses.replace(self, harmonics=H).to_periodic()

    def waveform(self, t):
        """The pulse train ``F(t)`` itself (all harmonics; mean included) at times ``t`` [s], shape of ``t``.

        Examples
        --------
        >>> float(PulseTrain(500.0, 30.0, 4e-3).waveform(2e-3))
        500.0
        """
        t = np.asarray(t, dtype=float)
        tau = np.mod(t, 1.0 / self.rate)
        u = tau / self.width
        inside = u < 1.0
        if self.shape == "rectangular":
            y = np.where(inside, self.peak, 0.0)
        elif self.shape == "half-sine":
            y = np.where(inside, self.peak * np.sin(np.pi * np.minimum(u, 1.0)), 0.0)
        else:
            y = np.where(inside, self.peak * (1.0 - np.abs(2.0 * u - 1.0)), 0.0)
        if self.quantity == "acceleration":
            y = y - self.peak * self.width * self.rate * _SHAPE_MEAN[self.shape]
        return y

    def forcing(self, *, dynamic: bool = True):
        """The pulse train exactly, piece by piece over one period (:class:`harmonic.engine.periodic.Forcing`).

        ``dynamic``: less its mean (the vibration; always for an acceleration). Pieces, with
        ``w`` the width, ``T = 1 / rate`` and ``m`` the mean taken off:

        - rectangular: ``P - m`` on ``[0, w)``, ``-m`` on ``[w, T)``;
        - half-sine: ``Re(-i P e^{i pi t / w}) - m`` on ``[0, w)``, ``-m`` after;
        - triangular: ``2 P t / w - m`` on ``[0, w/2)``, ``P (1 - 2 t' / w) - m`` on the second half
          (``t'`` from its start), ``-m`` after.

        Examples
        --------
        >>> f = PulseTrain(500.0, 30.0, 4e-3).forcing(dynamic=False)
        >>> [round(p.length, 6) for p in f.pieces], float(f.force(np.array([2e-3]))[0])
        ([0.004, 0.029333], 500.0)
        """
        from .engine.periodic import Forcing, Piece

        P, w, T = float(self.peak), float(self.width), 1.0 / float(self.rate)
        m = P * w / T * _SHAPE_MEAN[self.shape] if (dynamic or self.quantity == "acceleration") else 0.0

        def piece(length, terms):
            terms = [(a, p, mu) for a, p, mu in terms if a != 0]
            a = np.array([t[0] for t in terms], dtype=complex)
            return Piece(length, a, np.array([t[1] for t in terms], dtype=int),
                         np.array([t[2] for t in terms], dtype=complex))

        if self.shape == "rectangular":
            pulse = [piece(w, [(P - m, 0, 0.0)])]
        elif self.shape == "half-sine":
            pulse = [piece(w, [(-1j * P, 0, 1j * math.pi / w), (-m, 0, 0.0)])]
        else:
            pulse = [piece(w / 2, [(2 * P / w, 1, 0.0), (-m, 0, 0.0)]),
                     piece(w / 2, [(P - m, 0, 0.0), (-2 * P / w, 1, 0.0)])]
        return Forcing((*pulse, piece(T - w, [(-m, 0, 0.0)])))

    def to_periodic(self) -> Periodic:
        """The same excitation as a :class:`Periodic` (H harmonics, the mean)."""
        _, F = self.coefficients()
        return Periodic(self.rate, tuple(F.tolist()), mean=self.mean, quantity=self.quantity)

    @property
    def label(self) -> str:
        return (f"{self.shape} pulses {_fmt(self.peak)} {UNITS[self.quantity]}, {_fmt(self.rate)} Hz, "
                f"{_fmt(self.width * 1e3)} ms")


@dataclass(frozen=True)
class RandomBands:
    """Stationary zero-mean Gaussian excitation, one-sided PSD constant on each band.

    Parameters
    ----------
    bands : sequence of (f_lo, f_hi, S)
        Sorted, non-overlapping bands ``0 < f_lo < f_hi`` [Hz] with the one-sided
        PSD ``S >= 0`` on each [N^2/Hz, or (m/s^2)^2/Hz for an acceleration]. The
        variance is ``sum S (f_hi - f_lo)``.
    quantity : {"force", "acceleration"}
        For an acceleration, the force PSD is ``S / |w^2 H_dd|^2`` at each frequency.
    scale : float or 1-D array
        A factor on every PSD (a band level; powers scale with it), > 0.

    Examples
    --------
    >>> r = RandomBands([(20.0, 100.0, 2.0), (100.0, 400.0, 0.5)])
    >>> round(r.rms, 9), r.label
    (17.606816862, 'random 2 bands 20-400 Hz, 17.61 N rms')
    >>> RandomBands([(20.0, 100.0, 2.0), (90.0, 400.0, 0.5)])
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: RandomBands.bands: band 2 (90-400 Hz) overlaps band 1 (20-100 Hz)
    """

    bands: tuple
    quantity: str = "force"
    scale: float = 1.0

    PARAMETERS = ("scale",)
    UNITS_OF = {"scale": "1"}

    def __post_init__(self):
        _quantity(self.quantity)
        object.__setattr__(self, "scale", _scalar(self.scale, "RandomBands.scale", positive=True))
        try:
            rows = [tuple(b) for b in self.bands]
        except TypeError:
            raise HarmonicError(f"RandomBands.bands must be a sequence of (f_lo, f_hi, S), got {self.bands!r}") \
                from None
        if not rows:
            raise HarmonicError("RandomBands.bands must hold at least one band, got none")
        out = []
        for i, row in enumerate(rows, start=1):
            if len(row) != 3:
                raise HarmonicError(f"RandomBands.bands: band {i} must be (f_lo, f_hi, S), got {row!r}")
            lo = _scalar(row[0], f"RandomBands.bands: band {i} f_lo", positive=True, allow_array=False)
            hi = _scalar(row[1], f"RandomBands.bands: band {i} f_hi", positive=True, allow_array=False)
            S = _scalar(row[2], f"RandomBands.bands: band {i} PSD", nonneg=True, allow_array=False)
            if not lo < hi:
                raise HarmonicError(f"RandomBands.bands: band {i} needs f_lo < f_hi, got {lo:g} and {hi:g} Hz")
            if out and lo < out[-1][0]:
                raise HarmonicError(f"RandomBands.bands must be sorted by frequency: band {i} ({lo:g}-{hi:g} Hz) "
                                    f"comes after band {i - 1} ({out[-1][0]:g}-{out[-1][1]:g} Hz)")
            if out and lo < out[-1][1]:
                raise HarmonicError(f"RandomBands.bands: band {i} ({lo:g}-{hi:g} Hz) overlaps band {i - 1} "
                                    f"({out[-1][0]:g}-{out[-1][1]:g} Hz)")
            out.append((lo, hi, S))
        object.__setattr__(self, "bands", tuple(out))

    @property
    def fundamental(self) -> float:
        return float("nan")

    @property
    def mean(self) -> float:
        return 0.0

    @property
    def table(self) -> np.ndarray:
        """The bands as an array (B, 3): f_lo [Hz], f_hi [Hz], S (scale applied)."""
        t = np.array(self.bands, dtype=float)
        t[:, 2] *= self.scale if not isinstance(self.scale, tuple) else 1.0
        return t

    @property
    def rms(self) -> float:
        """RMS of the excitation, ``sqrt(sum S (f_hi - f_lo))`` (scale applied)."""
        t = self.table
        return float(np.sqrt(np.sum(t[:, 2] * (t[:, 1] - t[:, 0]))))

    @property
    def label(self) -> str:
        t = self.table
        return (f"random {len(self.bands)} bands {_fmt(t[0, 0])}-{_fmt(t[-1, 1])} Hz, "
                f"{self.rms:.4g} {UNITS[self.quantity]} rms")

    @classmethod
    def third_octave(cls, centres, rms, *, quantity: str = "force") -> "RandomBands":
        """Bands from one-third-octave RMS values (base-10 bands of IEC 61260).

        Each nominal centre is snapped to the exact midband ``10^(n/10)`` Hz (within
        6 %), the band is ``[f_m 10^-0.05, f_m 10^0.05]`` and ``S = rms^2 / (f_hi - f_lo)``;
        adjacent bands then touch exactly.

        Examples
        --------
        >>> r = RandomBands.third_octave([100, 125], [3.0, 4.0])
        >>> round(r.rms, 12)
        5.0
        """
        c, r = np.atleast_1d(np.asarray(centres, dtype=float)), np.atleast_1d(np.asarray(rms, dtype=float))
        if c.ndim != 1 or c.shape != r.shape:
            raise HarmonicError(f"third_octave needs as many RMS values as centres, got {c.size} and {r.size}")
        bands = []
        for fc, x in zip(c, r):
            if not (math.isfinite(fc) and fc > 0):
                raise HarmonicError(f"third_octave: centre must be > 0 and finite Hz, got {float(fc)!r}")
            if not (math.isfinite(x) and x >= 0):
                raise HarmonicError(f"third_octave: rms must be >= 0 and finite, got {float(x)!r}")
            n = round(10.0 * math.log10(fc))
            fm = 10.0 ** (n / 10.0)
            if abs(fc / fm - 1.0) > 0.06:
                raise HarmonicError(f"third_octave: {float(fc):g} Hz is not a one-third-octave centre "
                                    f"(nearest {fm:.4g} Hz)")
            lo, hi = 10.0 ** ((n - 0.5) / 10.0), 10.0 ** ((n + 0.5) / 10.0)   # shared edges, bit for bit
            bands.append((lo, hi, float(x) ** 2 / (hi - lo)))
        return cls(tuple(bands), quantity=quantity)


def expand(excitation) -> tuple[list, str | None, np.ndarray | None]:
    """The scalar excitations of one whose parameter is an array: ``(items, parameter, values)``.

    Examples
    --------
    >>> items, name, values = expand(PulseTrain(500.0, [20.0, 40.0], 4e-3))
    >>> [e.rate for e in items], name, values.tolist()
    ([20.0, 40.0], 'rate', [20.0, 40.0])
    """
    arrays = _arrays(excitation)
    if not arrays:
        return [excitation], None, None
    name = arrays[0]
    values = np.asarray(getattr(excitation, name), dtype=float)
    return [dataclasses.replace(excitation, **{name: float(v)}) for v in values], name, values
