"""One-third-octave spectrum of a recording per axis, unweighted and Wh-weighted, with confidence intervals.

Two readings of the record (``method=``):

- ``"welch"`` (default, any length, read in pieces): the one-sided PSD by Welch's
  method, Hann segments of ``segment`` samples (default the power of two at or
  above 4 s, or the whole record if shorter), 50 % overlap (segments not
  detrended: a mean leaks only into lines 0 and 1 of a Hann segment, below the
  bands), ``P_k = 2 |X_k|^2 / (rate sum w^2)``, averaged over the K segments. A band's
  mean square is ``sum_k P_k df`` over the lines whose frequency lies in
  ``[f_lo, f_hi)`` (the band edges of :func:`harmonic.recording.band_edges`,
  shared, so every line is in one band); weighted: ``sum_k P_k |Wh(f_k)|^2 df``
  (the analogue Wh applied to the spectrum). Confidence: for a stationary
  Gaussian record each band value is ``S chi^2_nu / nu`` with
  ``nu = 2 K_eff M^2 / sum_{k,l} rho_{|k-l|}``: M lines in the band, adjacent-line
  correlations of the Hann periodogram ``rho_1 = 4/9``, ``rho_2 = 1/36`` (from the
  Fourier coefficients of ``w^2``), and ``K_eff = K / (1 + 2 c^2 (1 - 1/K))``
  with ``c = sum w_n w_{n+D} / sum w_n^2 = 1/3`` the overlap correlation (Welch
  1967). The interval at ``confidence`` is ``[nu S / chi2(1-a/2), nu S / chi2(a/2)]``.
- ``"fft"``: the record is one period; exact band values from its FFT lines
  (rectangular window): ``sum_k 2 |X_k|^2 / N^2`` over the lines in the band (no
  interval: nothing is estimated).

Examples
--------
>>> import numpy as np
>>> from harmonic.recording import Recording
>>> t = np.arange(20_000) / 10_000.0
>>> r = Recording(np.sqrt(2) * 3.0 * np.sin(2 * np.pi * 80.0 * t), 10_000.0)
>>> ds = spectrum(r, method="fft")
>>> float(ds.band_rms.sel(band=80.0, weighting="unweighted").squeeze().round(12))
3.0
"""

from __future__ import annotations

import math

import numpy as np

from .errors import HarmonicError
from .recording import NOMINAL, _BANDS, Recording, band_edges
from .weighting import wh

__all__ = ["spectrum", "Welch", "band_sums", "band_dof", "segment_length", "RHO", "OVERLAP_CORRELATION"]

#: Correlation of adjacent (1) and next (2) lines of a Hann periodogram.
RHO = (1.0, 4.0 / 9.0, 1.0 / 36.0)
#: Correlation of Hann segments at 50 % overlap: sum w_n w_{n+N/2} / sum w_n^2.
OVERLAP_CORRELATION = 1.0 / 3.0


def segment_length(rate: float, n: int) -> int:
    """Welch segment: the power of two at or above 4 s of samples, at most the record length ``n``.

    Examples
    --------
    >>> segment_length(10_000.0, 10**7), segment_length(10_000.0, 5000)
    (65536, 5000)
    """
    return int(min(n, 2 ** math.ceil(math.log2(4.0 * rate))))


class Welch:
    """Welch PSD accumulated over pieces (axis, m) of a record: :meth:`feed`, then :meth:`result`."""

    def __init__(self, rate: float, segment: int):
        from scipy.signal import get_window

        self.rate, self.n = float(rate), int(segment)
        self.hop = max(1, self.n // 2)
        self.w = get_window("hann", self.n) if self.n > 2 else np.ones(self.n)
        self.sum = None
        self.count = 0
        self.tail = None

    def feed(self, x: np.ndarray) -> None:
        buf = x if self.tail is None else np.concatenate([self.tail, x], axis=1)
        m = buf.shape[1]
        k = 0 if m < self.n else (m - self.n) // self.hop + 1
        if k:
            from numpy.lib.stride_tricks import sliding_window_view

            seg = sliding_window_view(buf[:, :(k - 1) * self.hop + self.n], self.n, axis=-1)[:, ::self.hop]
            X = np.fft.rfft(seg * self.w, axis=-1)                               # (axis, k, F)
            p = np.einsum("ikf,ikf->if", X.real, X.real) + np.einsum("ikf,ikf->if", X.imag, X.imag)
            self.sum = p if self.sum is None else self.sum + p
            self.count += k
        self.tail = buf[:, k * self.hop:]

    def result(self):
        """``(f (F,), psd (axis, F), K)``: one-sided PSD [(m/s^2)^2/Hz] and the number of segments."""
        if self.count == 0:
            raise HarmonicError(f"Welch: the record is shorter than one segment ({self.n} samples)")
        scale = np.full(self.n // 2 + 1, 2.0)
        scale[0] = 1.0
        if self.n % 2 == 0:
            scale[-1] = 1.0
        psd = self.sum * scale / (self.rate * np.sum(self.w**2) * self.count)
        return np.fft.rfftfreq(self.n, 1.0 / self.rate), psd, self.count


def _band_index(f: np.ndarray, numbers) -> np.ndarray:
    """Band of each line (index into ``numbers``; -1 outside)."""
    lo, _, hi = band_edges(numbers)
    idx = np.searchsorted(lo, f, side="right") - 1
    ok = (idx >= 0) & (f < hi[np.clip(idx, 0, None)])
    return np.where(ok, idx, -1)


def band_sums(f: np.ndarray, power: np.ndarray, numbers=_BANDS) -> np.ndarray:
    """Sum of ``power`` (..., F) over the lines of each band: (..., B).

    Examples
    --------
    >>> band_sums(np.array([6.0, 6.5, 8.0, 100.0]), np.array([1.0, 2.0, 4.0, 8.0]), [8, 9]).tolist()
    [3.0, 4.0]
    """
    idx = _band_index(np.asarray(f, dtype=float), numbers)
    power = np.asarray(power, dtype=float)
    keep = idx >= 0
    P = power.reshape(-1, power.shape[-1])[:, keep]
    out = np.zeros((P.shape[0], len(numbers)))
    np.add.at(out, (slice(None), idx[keep]), P)
    return out.reshape(power.shape[:-1] + (len(numbers),))


def band_dof(f: np.ndarray, segments: int, numbers=_BANDS) -> np.ndarray:
    """Equivalent degrees of freedom of each band's Welch estimate (module docstring), (B,).

    Examples
    --------
    >>> band_dof(np.arange(0, 50, 0.25), 1, [8]).round(2).tolist()
    [6.75]
    """
    idx = _band_index(np.asarray(f, dtype=float), numbers)
    K = segments
    c2 = OVERLAP_CORRELATION**2
    k_eff = K / (1.0 + 2.0 * c2 * (1.0 - 1.0 / K)) if K > 1 else 1.0
    out = np.zeros(len(numbers))
    for b in range(len(numbers)):
        M = int(np.sum(idx == b))
        if M == 0:
            continue
        corr = M + sum(2.0 * (M - j) * RHO[j] for j in (1, 2) if M > j)
        out[b] = 2.0 * k_eff * M * M / corr
    return out


def spectrum(recording: Recording, *, method: str = "welch", segment: int | None = None,
             confidence: float = 0.95):
    """One-third-octave band RMS per axis (6.3-1250 Hz), unweighted and Wh-weighted, as a Dataset.

    Parameters
    ----------
    recording : Recording
    method : {"welch", "fft"}, keyword-only
        See the module docstring.
    segment : int or None, keyword-only
        Welch segment length [samples].
    confidence : float, keyword-only
        Level of the Welch interval, in (0, 1).

    Returns
    -------
    xarray.Dataset
        ``band_rms`` (axis, weighting, band) [m/s^2], ``band_rms_low``/``band_rms_high``
        (Welch confidence bounds), ``dof`` (band); ``psd`` (axis, line) and
        ``line_frequency`` (line) for Welch; coords ``band`` (nominal centre [Hz]),
        ``band_lower``, ``band_midband``, ``band_upper`` [Hz].
    """
    if not 0 < confidence < 1:
        raise HarmonicError(f"confidence must be in (0, 1), got {confidence!r}")
    if method == "fft":
        f, power = fft_lines(recording.values(), recording.rate)
        acc = None
    elif method == "welch":
        n = recording.shape[1]
        seg = segment_length(recording.rate, n) if segment is None else int(segment)
        if not 8 <= seg <= n:
            raise HarmonicError(f"segment must be from 8 to the record length ({n}) samples, got {segment!r}")
        acc = Welch(recording.rate, seg)
        for x in recording.pieces():
            acc.feed(x)
        f, psd, K = acc.result()
        power = psd * (f[1] - f[0])
    else:
        raise HarmonicError(f"method must be 'welch' or 'fft', got {method!r}")
    return band_dataset(recording, f, power, None if acc is None else (psd, K), confidence, method)


def fft_lines(x: np.ndarray, rate: float):
    """``(f, mean square per line)`` of (axis, N) samples read as one period: ``2 |X_k|^2 / N^2`` (DC, Nyquist once).

    Examples
    --------
    >>> f, p = fft_lines(np.array([[1.0, -1.0, 1.0, -1.0]]), 4.0)
    >>> f.tolist(), p.tolist()
    ([0.0, 1.0, 2.0], [[0.0, 0.0, 1.0]])
    """
    n = x.shape[-1]
    X = np.fft.rfft(x - x.mean(axis=-1, keepdims=True), axis=-1)
    p = 2.0 * (X.real**2 + X.imag**2) / n**2
    p[..., 0] /= 2.0
    if n % 2 == 0:
        p[..., -1] /= 2.0
    return np.fft.rfftfreq(n, 1.0 / rate), p


def band_dataset(recording: Recording, f, power, welch, confidence: float, method: str):
    """The spectrum Dataset from line frequencies ``f`` (F,) and mean squares per line ``power`` (axis, F)."""
    import xarray as xr

    w2 = np.abs(wh(f)) ** 2
    ms = np.stack([band_sums(f, power), band_sums(f, power * w2)], axis=1)       # (axis, 2, B)
    lo, mid, hi = band_edges()
    data = {"band_rms": (("axis", "weighting", "band"), np.sqrt(ms),
                         {"long_name": "One-third-octave band RMS acceleration", "units": "m/s^2"})}
    if welch is not None:
        from scipy.stats import chi2

        psd, K = welch
        nu = band_dof(f, K)
        a = 1.0 - confidence
        with np.errstate(divide="ignore", invalid="ignore"):
            low = np.where(nu > 0, nu / chi2.ppf(1.0 - a / 2.0, np.maximum(nu, 1e-9)), np.nan)
            high = np.where(nu > 0, nu / chi2.ppf(a / 2.0, np.maximum(nu, 1e-9)), np.nan)
        data["band_rms_low"] = (("axis", "weighting", "band"), np.sqrt(ms * low),
                                {"long_name": f"Lower {confidence:.0%} confidence bound of the band RMS (Welch)",
                                 "units": "m/s^2"})
        data["band_rms_high"] = (("axis", "weighting", "band"), np.sqrt(ms * high),
                                 {"long_name": f"Upper {confidence:.0%} confidence bound of the band RMS (Welch)",
                                  "units": "m/s^2"})
        data["dof"] = (("band",), nu, {"long_name": "Equivalent degrees of freedom of the band estimate",
                                       "units": "1"})
        data["psd"] = (("axis", "line"), psd, {"long_name": "One-sided PSD of the acceleration (Welch)",
                                               "units": "(m/s^2)^2/Hz"})
        data["line_frequency"] = (("line",), f, {"long_name": "Frequency of the PSD line", "units": "Hz"})
        extra = {"segments": int(K), "segment_samples": int(2 * (f.size - 1) if f.size > 1 else 1)}
    else:
        extra = {}
    coords = {"axis": ("axis", list(recording.axes), {"long_name": "Axis"}),
              "weighting": ("weighting", ["unweighted", "Wh"], {"long_name": "Frequency weighting"}),
              "band": ("band", list(NOMINAL), {"long_name": "One-third-octave band, nominal centre (ISO 266)",
                                               "units": "Hz"}),
              "band_lower": ("band", lo, {"long_name": "Lower band edge 10^((n-0.5)/10)", "units": "Hz"}),
              "band_midband": ("band", mid, {"long_name": "Exact midband 10^(n/10)", "units": "Hz"}),
              "band_upper": ("band", hi, {"long_name": "Upper band edge 10^((n+0.5)/10)", "units": "Hz"})}
    return xr.Dataset(data, coords=coords, attrs={"title": "harmonic: one-third-octave spectrum of a recording",
                                                  "method": method, "recording": recording.name or "",
                                                  "confidence": confidence, **extra})
