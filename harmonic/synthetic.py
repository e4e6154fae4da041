"""Synthetic but realistic tri-axial handle recordings of two tools (for the exposure report and examples).

Both are exactly periodic in their record (every component on the record's FFT
lines), so the periodic reading of :func:`harmonic.respond` is exact for them,
and stationary enough for the random reading. Seeds fix every random draw.

- :func:`rotary_hammer`: a blow every ``1 / blows`` s (default 40 Hz, 2400 blows
  per minute). Each blow is a push, a half-sine ``P_a sin(pi t / w)`` of width
  ``w = 2.5 ms``, followed by a ringing of the tool body,
  ``R_a e^{-t / tau} sin(2 pi f_a t)`` (``tau = 1.2 ms``), per axis ``a``
  (z, the hammering axis: P 180, R 300 m/s^2, f 330 Hz; x: 60, 110 m/s^2, 410 Hz;
  y: 45, 90 m/s^2, 270 Hz), the pulses less their mean; plus stationary Gaussian
  noise on the lines 10-1400 Hz (RMS 4, 3, 3 m/s^2 on z, x, y).
- :func:`grinder`: a rotating unbalance at ``rotation`` (default 140 Hz, 8400
  rpm) in the plane of the disc, ``U cos / U sin`` on x and y (U = 40 m/s^2) with
  the second harmonic (8 m/s^2) and a smaller axial part on z (6 m/s^2); plus
  grinding noise, Gaussian on the lines 40-1400 Hz (RMS 14 m/s^2 on x and y,
  8 m/s^2 on z), and a hand sway near 0.7 Hz of 0.5 m/s^2 (below the Wh band).

Examples
--------
>>> r = grinder(seconds=1.0, rate=4096.0)
>>> r.axes, r.shape
(('x', 'y', 'z'), (3, 4096))
"""

from __future__ import annotations

import numpy as np

from .recording import Recording

__all__ = ["rotary_hammer", "grinder", "periodic_noise"]


def periodic_noise(n: int, rate: float, lo: float, hi: float, rms: float, rng) -> np.ndarray:
    """Gaussian noise on the FFT lines ``lo <= f <= hi`` of an ``n``-sample record, scaled to ``rms``, (n,).

    Examples
    --------
    >>> x = periodic_noise(1024, 1024.0, 10.0, 100.0, 2.0, np.random.default_rng(0))
    >>> round(float(np.sqrt(np.mean(x**2))), 12)
    2.0
    """
    f = np.fft.rfftfreq(n, 1.0 / rate)
    X = np.zeros(f.size, complex)
    on = (f >= lo) & (f <= hi)
    X[on] = rng.standard_normal(on.sum()) + 1j * rng.standard_normal(on.sum())
    x = np.fft.irfft(X, n=n)
    return x * (rms / np.sqrt(np.mean(x**2)))


def _check_whole(seconds: float, rate: float, f: float, what: str) -> int:
    n = int(round(seconds * rate))
    cycles = f * n / rate
    if abs(cycles - round(cycles)) > 1e-9:
        raise ValueError(f"{what}: {f:g} Hz must make whole cycles in {n} samples at {rate:g} Hz")
    return n


def rotary_hammer(*, seconds: float = 8.0, rate: float = 10_240.0, blows: float = 40.0, seed: int = 2015,
                  name: str = "rotary hammer (synthetic)") -> Recording:
    """The synthetic rotary hammer recording (module docstring): (x, y, z) [m/s^2]."""
    n = _check_whole(seconds, rate, blows, "blows")
    t = np.arange(n) / rate
    tau_b = np.mod(t, 1.0 / blows)
    rng = np.random.default_rng(seed)
    w, tau = 2.5e-3, 1.2e-3
    spec = {"x": (60.0, 110.0, 410.0, 3.0), "y": (45.0, 90.0, 270.0, 3.0), "z": (180.0, 300.0, 330.0, 4.0)}
    out = []
    for a in ("x", "y", "z"):
        P, R, fr, noise = spec[a]
        push = np.where(tau_b < w, P * np.sin(np.pi * np.minimum(tau_b, w) / w), 0.0)
        ring = R * np.exp(-tau_b / tau) * np.sin(2 * np.pi * fr * tau_b)
        x = push + ring
        out.append(x - x.mean() + periodic_noise(n, rate, 10.0, 1400.0, noise, rng))
    return Recording(np.array(out), rate, name=name)


def grinder(*, seconds: float = 8.0, rate: float = 10_240.0, rotation: float = 140.0, seed: int = 44,
            name: str = "grinder (synthetic)") -> Recording:
    """The synthetic angle grinder recording (module docstring): (x, y, z) [m/s^2]."""
    n = _check_whole(seconds, rate, rotation, "rotation")
    t = np.arange(n) / rate
    rng = np.random.default_rng(seed)
    ph = 2 * np.pi * rotation * t
    sway = 0.5 * np.sin(2 * np.pi * (round(0.7 * seconds) / seconds) * t)
    x = 40.0 * np.cos(ph) + 8.0 * np.cos(2 * ph + 0.4) + periodic_noise(n, rate, 40.0, 1400.0, 14.0, rng) + sway
    y = 40.0 * np.sin(ph) + 8.0 * np.sin(2 * ph + 0.4) + periodic_noise(n, rate, 40.0, 1400.0, 14.0, rng)
    z = 6.0 * np.sin(ph + 1.0) + periodic_noise(n, rate, 40.0, 1400.0, 8.0, rng) + 0.5 * sway
    return Recording(np.array([x, y, z]), rate, name=name)
