"""The ISO 8041 hand-arm weighting Wh as a digital filter, and the weighting of a recording.

Discretisation (:func:`wh_sos`): impulse invariance with a two-tap correction.
The analogue ``Wh(s) = N(s) / D(s)`` of :mod:`harmonic.weighting` (degrees 3 and 6,
six simple poles ``p_i``, residues ``r_i``; strictly proper with relative degree 3,
so its impulse response is continuous at t = 0) is sampled exactly:

    H_ii(z) = sum_i T r_i / (1 - e^{p_i T} z^-1),        T = 1 / rate,

whose response is ``sum_k Wh(i (w + k ws))`` (Poisson summation: the analogue
response plus its aliases). The aliases are smooth over the band, and two FIR
taps ``c_0 + c_1 z^-1``, chosen by least squares to cancel them relative to
``|Wh|`` at 400 log-spaced frequencies from the lower edge of the 6.3 Hz band to
``min(rate / 8, upper edge of the 1250 Hz band)``, remove them:
``H(z) = H_ii(z) + c_0 + c_1 z^-1``. The sum is one rational function of degree 7
(poles ``e^{p_i T}`` and one at 0), factored into four second-order sections
(:func:`scipy.signal.zpk2sos`) for :func:`scipy.signal.sosfilt`. Measured
(:func:`wh_digital_error`, tests): at most about 0.004 dB from ``|Wh|`` over
6.3-1250 Hz up to rate/8 at every rate from 2825 Hz up (plain impulse
invariance: 0.2 dB at 3 kHz, 0.08 dB at 5 kHz; bilinear with pre-warping at each
corner: 0.5-0.9 dB at rate/8). The zeros of the sections are found in
``u = (z - 1) / T``, where they are as spread as the analogue ones (in ``z`` they
crowd at 1 at high rates, and their roots lost digits: 1e-3 at 96 kHz, differing
between CPUs); the factored form then agrees with the sum it comes from to 2e-11
relative up to 10 kHz and 3e-9 at 96 kHz, and its DC gain is 4e-6 at 10 kHz
(1e-9 at 96 kHz) where Wh has 0. The filter starts primed (:func:`prime`): in the state
that the record's own last :data:`PRIME` seconds leave it in (started in the
steady state of their first sample, :func:`scipy.signal.sosfilt_zi`), i.e. the
record's periodic continuation. For a record of whole periods that is the steady
state, so the filter then agrees with the exact FFT weighting to its own
accuracy; for any record it avoids the ringing of a start from rest (the
high-pass at 6.3 Hz would ring for about 0.2 s and inflate peak and crest factor).

For a record of whole periods, weighting by FFT bins is exact
(:func:`weight` with ``method="fft"``): ``Y_k = X_k Wh(i w_k)`` with
``X = rfft(x - mean(x))``, ``y = irfft(Y)``.

Examples
--------
>>> sos = wh_sos(10_000.0)
>>> sos.shape
(4, 6)
>>> wh_digital_error(10_000.0) < 0.01
True
"""

from __future__ import annotations

import functools

import numpy as np

from .errors import HarmonicError
from .recording import _HI, _LO, Recording
from .weighting import wh, wh_polynomials

__all__ = ["prime", "primed", "PRIME", "wh_sos", "wh_digital_response", "wh_digital_error", "weight", "weighted_pieces", "fft_weighted", "WEIGHTINGS",
           "DISCRETISATION"]

#: Weightings offered by :func:`weight`.
WEIGHTINGS = ("Wh",)
#: One-line statement of the discretisation (written into results).
DISCRETISATION = ("ISO 8041 Wh: impulse invariance + 2-tap least-squares alias correction, 4 second-order sections "
                  "(scipy.signal.sosfilt), started in the steady state of the first sample")


#: Length of the record's end that primes the filter [s] (the high-pass at 6.3 Hz settles in about 0.2 s).
PRIME = 0.5


def prime(sos: np.ndarray, tail: np.ndarray) -> np.ndarray:
    """Filter state (sections, axis, 2) after the record's last samples ``tail`` (axis, m) (module docstring).

    Examples
    --------
    >>> sos = np.array(wh_sos(5000.0))
    >>> prime(sos, np.ones((2, 100))).shape
    (4, 2, 2)
    """
    from scipy.signal import sosfilt, sosfilt_zi

    zi = sosfilt_zi(sos)[:, None, :] * tail[None, :, :1]
    _, zi = sosfilt(sos, tail, axis=-1, zi=zi)
    return np.ascontiguousarray(zi)


def primed(recording: Recording, sos: np.ndarray) -> np.ndarray:
    """:func:`prime` on the last :data:`PRIME` seconds of ``recording`` (all of it if shorter)."""
    return prime(sos, recording.tail(int(round(PRIME * recording.rate))))        # tail: at most the record


def _fit_band(rate: float) -> np.ndarray:
    return np.geomspace(float(_LO[0]), min(rate / 8.0, float(_HI[-1])), 400)


@functools.lru_cache(maxsize=32)
def _design(rate: float):
    from scipy.signal import residue, zpk2sos

    num, den = wh_polynomials()
    r, p, _ = residue(num, den)
    T = 1.0 / rate
    a = np.exp(p * T)

    def parallel(f):
        z1 = np.exp(-2j * np.pi * np.asarray(f, dtype=float) / rate)
        return (r[None, :] * T / (1.0 - a[None, :] * z1[..., None])).sum(axis=-1)

    f = _fit_band(rate)
    z1 = np.exp(-2j * np.pi * f / rate)
    w = 1.0 / np.abs(wh(f))
    E = (wh(f) - parallel(f)) * w
    A = np.stack([w, w * z1], axis=1)
    c = np.linalg.lstsq(np.vstack([A.real, A.imag]), np.concatenate([E.real, E.imag]), rcond=None)[0]
    # The numerator times z^7, N7(z) = sum_i r_i T z^2 prod_{j!=i} (z - a_j) + (c0 z + c1) prod_j (z - a_j),
    # has its zeros crowded at z = 1 at high rates, where roots of its z-coefficients lose digits (and
    # differ between CPUs: 0.012 against 0.030 dB at 96 kHz). In u = (z - 1) / T, with
    # u_j = (a_j - 1) / T = expm1(p_j T) / T close to the analogue poles, z - a_j = T (u - u_j) and
    #     N7 = T^6 Q(u),  Q(u) = sum_i r_i (1 + T u)^2 prod_{j!=i} (u - u_j) + (c0 + c1 + c0 T u) prod_j (u - u_j),
    # whose zeros are as spread as the analogue ones; the zeros in z are 1 + T u_k.
    uj = np.expm1(p * T) / T
    sq = np.array([T * T, 2.0 * T, 1.0])                     # (1 + T u)^2, highest power first
    Q = np.polymul([c[0] * T, c[0] + c[1]], np.poly(uj)).astype(complex)
    for i in range(a.size):
        Q = np.polyadd(Q, r[i] * np.polymul(sq, np.poly(np.delete(uj, i))))
    zeros = 1.0 + T * np.roots(Q.real)
    poles = np.concatenate([a, [0.0]])
    gain = float((T * r.sum() + c[0]).real)                  # the z^7 coefficient of N7: N7(z) / z^7 at z -> oo
    sos = zpk2sos(zeros, poles, gain)
    return sos, parallel, c


def wh_sos(rate: float) -> np.ndarray:
    """Second-order sections (4, 6) of the digital Wh at ``rate`` [Hz] (see the module docstring).

    Examples
    --------
    >>> from scipy.signal import sosfreqz
    >>> _, h = sosfreqz(wh_sos(5000.0), worN=[16.0], fs=5000.0)
    >>> round(float(abs(h[0])), 3), round(float(abs(wh(16.0))), 3)
    (0.892, 0.892)
    """
    if isinstance(rate, (bool, str)) or not np.isfinite(rate) or rate <= 0:
        raise HarmonicError(f"rate must be > 0 and finite Hz, got {rate!r}")
    sos = _design(float(rate))[0].copy()
    sos.setflags(write=False)
    return sos


def wh_digital_response(frequency, rate: float) -> np.ndarray:
    """Complex response ``H(e^{i w / rate})`` of :func:`wh_sos` at ``frequency`` [Hz], shape of ``frequency``.

    Examples
    --------
    >>> bool(abs(abs(wh_digital_response(100.0, 10_000.0)) / abs(wh(100.0)) - 1) < 1e-3)
    True
    """
    from scipy.signal import sosfreqz

    f = np.asarray(frequency, dtype=float)
    _, h = sosfreqz(wh_sos(rate), worN=np.atleast_1d(f).ravel(), fs=float(rate))
    return h.reshape(f.shape)


def wh_digital_error(rate: float, *, upper: float | None = None) -> float:
    """Largest ``|20 log10(|H| / |Wh|)|`` [dB] over the 6.3-1250 Hz bands up to ``min(rate / 8, upper)``.

    The grid: 2000 log-spaced frequencies from the lower edge of the 6.3 Hz band
    (5.62 Hz) to the upper edge of the 1250 Hz band (1412.5 Hz) or rate/8.

    Examples
    --------
    >>> wh_digital_error(3000.0) < 0.01
    True
    """
    top = min(rate / 8.0, float(_HI[-1]) if upper is None else upper)
    f = np.geomspace(float(_LO[0]), top, 2000)
    return float(np.max(np.abs(20.0 * np.log10(np.abs(wh_digital_response(f, rate)) / np.abs(wh(f))))))


def weighted_pieces(recording: Recording, *, size: int | None = None):
    """``(x, y)`` pieces (axis, m) [m/s^2]: the samples and their Wh-filtered values, the filter state carried.

    Examples
    --------
    A constant (a sensor offset) leaves only the filter's small DC gain:

    >>> r = Recording(np.ones((1, 10)), 5000.0)
    >>> [float(abs(y).max()) < 1e-4 for _, y in weighted_pieces(r, size=4)]
    [True, True, True]
    """
    from scipy.signal import sosfilt

    from .recording import PIECE

    sos = np.array(wh_sos(recording.rate))            # writable: sosfilt's buffers refuse read-only ones
    zi = None
    for x in recording.pieces(size or PIECE):
        if zi is None:
            zi = primed(recording, sos)                                # (sections, axis, 2)
        y, zi = sosfilt(sos, x, axis=-1, zi=zi)
        yield x, y


def weight(recording: Recording, weighting: str = "Wh", *, method: str = "filter") -> Recording:
    """The Wh-weighted recording (in memory, m/s^2).

    Parameters
    ----------
    recording : Recording
    weighting : {"Wh"}
    method : {"filter", "fft"}, keyword-only
        ``"filter"``: the digital filter :func:`wh_sos` (any record; read in
        pieces). ``"fft"``: exact weighting by FFT bins, for a record of whole
        periods (the record less its mean; needs it in memory).

    Examples
    --------
    A sine on an FFT bin: weighted by ``|Wh(f)|`` exactly.

    >>> t = np.arange(10_000) / 10_000.0
    >>> r = Recording(np.sin(2 * np.pi * 80.0 * t), 10_000.0)
    >>> y = weight(r, method="fft").samples[0]
    >>> bool(abs(np.sqrt(np.mean(y**2)) - abs(wh(80.0)) / np.sqrt(2)) < 1e-12)
    True
    """
    if weighting not in WEIGHTINGS:
        raise HarmonicError(f"weighting must be one of {', '.join(WEIGHTINGS)}, got {weighting!r}")
    if not isinstance(recording, Recording):
        raise HarmonicError(f"weight takes a Recording, got {type(recording).__name__}")
    name = f"{recording.name or 'recording'} (Wh)"
    if method == "fft":
        y = fft_weighted(recording.values(), recording.rate)
    elif method == "filter":
        y = np.concatenate([y for _, y in weighted_pieces(recording)], axis=1)
    else:
        raise HarmonicError(f"method must be 'filter' or 'fft', got {method!r}")
    return Recording(y, recording.rate, axes=recording.axes, name=name)


def fft_weighted(x: np.ndarray, rate: float) -> np.ndarray:
    """Exact Wh weighting by FFT bins of (axis, N) samples (their mean removed), (axis, N).

    Examples
    --------
    >>> fft_weighted(np.ones((1, 8)), 100.0).tolist()
    [[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
    """
    n = x.shape[-1]
    X = np.fft.rfft(x - x.mean(axis=-1, keepdims=True), axis=-1)
    f = np.fft.rfftfreq(n, 1.0 / rate)
    return np.fft.irfft(X * wh(f), n=n, axis=-1)
