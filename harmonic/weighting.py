"""ISO 5349-1 frequency weighting Wh and the daily vibration exposure A(8).

The hand-arm weighting Wh of ISO 5349-1 is defined, as every weighting of
ISO 8041, as a product of analogue filters in the Laplace variable ``s = i w``
(:doc:`/guide/weighting`):

- band limiting, high-pass (f1 = 10^0.8 Hz) and low-pass (f2 = 10^3.1 Hz), both
  second-order Butterworth (Q1 = Q2 = 1/sqrt(2)):

      H_h(s) = s^2 / (s^2 + w1 s / Q1 + w1^2),     H_l(s) = w2^2 / (s^2 + w2 s / Q2 + w2^2);

- acceleration-velocity transition, f3 = f4 = 100 / (2 pi) Hz, Q4 = 0.64:

      H_t(s) = (s + w3) / (s^2 + w4 s / Q4 + w4^2) * w4^2 / w3;

- no upward step; gain K = 1.

``Wh(f) = K H_h H_l H_t`` (complex). Between the band limits and above f4 the
weighting falls as ``f4 / f`` (it weights velocity there); below f1 it rises as
``(f / f1)^2`` and above f2 it falls as ``f2^2 f4 / f^3``.

``a_hw`` is the RMS of the Wh-weighted acceleration at the handle (the drive
point): for a periodic acceleration with harmonic amplitudes ``A_k`` at ``f_k``,
``a_hw^2 = sum_k |Wh(f_k)|^2 |A_k|^2 / 2``; for a stationary random one with
one-sided PSD ``S_a``, ``a_hw^2 = int |Wh|^2 S_a df``. The daily exposure is
``A(8) = a_hw sqrt(T / 8 h)`` (ISO 5349-1, eq. 2).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import HarmonicError

__all__ = ["wh", "wh_magnitude", "wh_polynomials", "wh_state_space", "daily_exposure", "F1", "F2", "F3", "F4", "Q1", "Q2", "Q4"]

#: Band-limiting high-pass corner [Hz] (ISO 8041, Wh).
F1 = 10.0 ** 0.8
#: Band-limiting low-pass corner [Hz].
F2 = 10.0 ** 3.1
#: a-v transition [Hz].
F3 = 100.0 / (2.0 * math.pi)
F4 = 100.0 / (2.0 * math.pi)
#: Quality factors.
Q1 = Q2 = 1.0 / math.sqrt(2.0)
Q4 = 0.64


def wh(frequency):
    """The complex ISO 5349-1 weighting ``Wh(f)`` (ISO 8041 filter definition), any shape.

    Parameters
    ----------
    frequency : array_like
        Frequencies [Hz], finite and >= 0.

    Returns
    -------
    ndarray, complex, shape of ``frequency``
        ``Wh(i 2 pi f)`` [1] (see the module docstring for the formula).

    Examples
    --------
    >>> round(abs(complex(wh(16.0))), 4), round(abs(complex(wh(100.0))), 4)
    (0.892, 0.1602)
    >>> complex(wh(0.0))
    0j
    """
    f = np.asarray(frequency, dtype=float)
    if not np.all(np.isfinite(f) & (f >= 0)):
        bad = f[~(np.isfinite(f) & (f >= 0))].ravel()[0]
        raise HarmonicError(f"frequency must be finite and >= 0 Hz, got {float(bad)!r}")
    s = 2j * np.pi * f
    w1, w2, w3, w4 = (2.0 * np.pi * x for x in (F1, F2, F3, F4))
    high = s * s / (s * s + w1 * s / Q1 + w1 * w1)
    low = w2 * w2 / (s * s + w2 * s / Q2 + w2 * w2)
    transition = (s + w3) / (s * s + w4 * s / Q4 + w4 * w4) * (w4 * w4 / w3)
    return high * low * transition


def wh_polynomials():
    """Numerator and denominator of ``Wh(s)`` in powers of s, highest first (degrees 3 and 6).

    Examples
    --------
    >>> num, den = wh_polynomials()
    >>> len(num), len(den)
    (4, 7)
    """
    w1, w2, w3, w4 = (2.0 * np.pi * x for x in (F1, F2, F3, F4))
    num = np.polymul([1.0, 0.0, 0.0], np.array([w2 * w2]))
    num = np.polymul(num, np.array([1.0, w3]) * (w4 * w4 / w3))
    den = np.polymul(np.polymul([1.0, w1 / Q1, w1 * w1], [1.0, w2 / Q2, w2 * w2]), [1.0, w4 / Q4, w4 * w4])
    return num, den


def wh_state_space():
    """``(A, B, C)`` of Wh as a cascade of its three sections, every state scaled to the input: ``x' = A x + B u``, ``y = C x``.

    Each second-order section ``s^2 + a1 s + w0^2`` carries the states ``q`` and ``q' / w0``
    of the unit-gain low-pass ``q = w0^2 / (s^2 + a1 s + w0^2) v`` (so ``x1' = w0 x2``,
    ``x2' = -w0 x1 - a1 x2 + w0 v``): the a-v transition's output is
    ``q + q' / w3`` (``(s / w3 + 1)`` times its low-pass), it drives the band-limiting
    low-pass (output ``q``), which drives the high-pass (output
    ``s^2 / w1^2 q = v - q - q' / (Q1 w1)``). All states are of the size of the
    input, so the weighted output keeps full relative accuracy: the controllable
    canonical form of the product polynomial (states ``u / s^k``, coefficients up to
    ~1e20) loses about 1e-8 of it in the output ``C x``.

    Examples
    --------
    >>> A, B, C = wh_state_space()
    >>> s = 2j * np.pi * 16.0
    >>> bool(np.isclose((C @ np.linalg.solve(s * np.eye(6) - A, B))[0, 0], wh(16.0), rtol=1e-14))
    True
    """
    w1, w2, w3, w4 = (2.0 * np.pi * x for x in (F1, F2, F3, F4))
    A = np.zeros((6, 6))
    B = np.zeros((6, 1))
    C = np.zeros((1, 6))

    def section(i, w0, a1):
        A[i, i + 1], A[i + 1, i], A[i + 1, i + 1] = w0, -w0, -a1

    section(0, w4, w4 / Q4)                              # a-v transition, driven by u
    B[1, 0] = w4
    section(2, w2, w2 / Q2)                              # low-pass, driven by x0 + (w4 / w3) x1
    A[3, 0] += w2
    A[3, 1] += w2 * w4 / w3
    section(4, w1, w1 / Q1)                              # high-pass section, driven by x2
    A[5, 2] += w1
    C[0, 2], C[0, 4], C[0, 5] = 1.0, -1.0, -1.0 / Q1     # v - q - q' / (Q1 w1)
    return A, B, C


def wh_magnitude(frequency):
    """``|Wh(f)|`` [1], shape of ``frequency``.

    Examples
    --------
    >>> float(wh_magnitude(8.0).round(4))
    0.8766
    """
    return np.abs(wh(frequency))


def daily_exposure(a_hw, hours):
    """Daily vibration exposure ``A(8) = a_hw sqrt(T / 8 h)`` [m/s^2] (ISO 5349-1, eq. 2).

    Parameters
    ----------
    a_hw : array_like
        Wh-weighted RMS acceleration [m/s^2], >= 0.
    hours : array_like
        Daily exposure duration T [h], >= 0; broadcasts against ``a_hw``.

    Returns
    -------
    ndarray or float
        A(8) [m/s^2].

    Examples
    --------
    >>> float(daily_exposure(5.0, 2.0))
    2.5
    """
    a = np.asarray(a_hw, dtype=float)
    t = np.asarray(hours, dtype=float)
    for name, x in (("a_hw", a), ("hours", t)):
        if not np.all(np.isfinite(x) & (x >= 0)):
            bad = x[~(np.isfinite(x) & (x >= 0))].ravel()[0]
            raise HarmonicError(f"{name} must be finite and >= 0, got {float(bad)!r}")
    out = a * np.sqrt(t / 8.0)
    return float(out) if out.ndim == 0 else out
