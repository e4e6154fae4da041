"""Spectral integrals over frequency bands, adaptive, with an error estimate.

The moments of a linear system's stationary response to a band-limited random
force are integrals over each band of ``S |H(f)|^2``-type functions
(:doc:`/guide/excitations`): rational functions of ``w`` that are smooth but sharply peaked at
the lightly damped modes. :func:`band_integrals` integrates a vector of such
non-negative functions over many bands at once:

- each band is first cut at log-spaced points and at the given breakpoints (the
  modes' damped frequencies and their half-power points: resonances resolved);
- on every interval, the ``n``-point Gauss-Legendre rule on the whole interval
  (``G``) and on its two halves (``G2``) are compared; ``|G2 - G|`` is the error
  estimate of ``G2`` (a strict over-estimate once the rule converges: for smooth
  integrands the error of ``G2`` is smaller than that of ``G`` by about
  ``2^{-2n}``);
- intervals are bisected, all bands and components together in one batched
  evaluation per pass, until for every band and component
  ``sum |G2 - G| <= rtol * |I|`` (or ``abs_floor``).

No Python loop over frequencies: each pass calls ``func`` once on all nodes.
"""

from __future__ import annotations

import numpy as np

from ..errors import HarmonicError

__all__ = ["band_integrals", "NODES", "RTOL"]

#: Gauss-Legendre nodes per (half-)interval.
NODES = 16
#: Default relative tolerance on the error estimate (the issue asks <= 1e-9 on the integral).
RTOL = 1e-11
_X, _W = np.polynomial.legendre.leggauss(NODES)


def _initial(bands: np.ndarray, breakpoints, pieces: int) -> tuple[np.ndarray, np.ndarray]:
    lo_all, hi_all, owner = [], [], []
    bp = np.sort(np.asarray(breakpoints, dtype=float).ravel()) if breakpoints is not None else np.empty(0)
    for b, (lo, hi) in enumerate(bands):
        cuts = np.geomspace(lo, hi, pieces + 1)
        inner = bp[(bp > lo) & (bp < hi)]
        edges = np.unique(np.concatenate([cuts, inner]))
        lo_all.append(edges[:-1])
        hi_all.append(edges[1:])
        owner.append(np.full(edges.size - 1, b))
    return np.stack([np.concatenate(lo_all), np.concatenate(hi_all)], axis=-1), np.concatenate(owner)


def _rules(func, iv: np.ndarray):
    """``G`` (whole) and ``G2`` (two halves) of every interval: (I, q) each."""
    lo, hi = iv[:, 0:1], iv[:, 1:2]
    mid = 0.5 * (lo + hi)
    h = 0.5 * (hi - lo)
    x = np.concatenate([mid + h * _X, 0.5 * (lo + mid) + 0.5 * h * _X, 0.5 * (mid + hi) + 0.5 * h * _X], axis=1)
    y = np.asarray(func(x.ravel()))                         # (3 * I * NODES, q)
    y = y.reshape(iv.shape[0], 3, NODES, -1)
    whole = h * np.einsum("n,inq->iq", _W, y[:, 0])
    halves = 0.5 * h * (np.einsum("n,inq->iq", _W, y[:, 1]) + np.einsum("n,inq->iq", _W, y[:, 2]))
    return whole, halves


def band_integrals(func, bands, *, breakpoints=None, rtol: float = RTOL, abs_floor: float = 0.0,
                   pieces: int = 4, max_passes: int = 60, max_intervals: int = 200_000):
    """Integrals of a vector of functions over each band, with an error estimate.

    Parameters
    ----------
    func : callable
        ``func(f)`` with ``f`` of shape (M,) [Hz] returns (M, q): q integrands at
        each frequency (finite, real; non-negative integrands make the relative
        criterion meaningful).
    bands : array_like, shape (B, 2)
        ``[f_lo, f_hi]`` of each band [Hz], f_lo < f_hi.
    breakpoints : array_like, optional
        Frequencies where the integrands change fast (resonances) [Hz]; every
        band is cut there first.
    rtol : float, keyword-only
        Target of the error estimate relative to each integral.
    abs_floor : float, keyword-only
        Absolute error accepted for every component (for integrals that are 0).
    pieces : int, keyword-only
        Log-spaced pieces every band is cut into first.
    max_passes, max_intervals : int, keyword-only
        Limits; if reached, the returned error estimate says how far it got.

    Returns
    -------
    integral : ndarray, shape (B, q)
    error : ndarray, shape (B, q)
        Sum over the band's intervals of ``|G2 - G|`` (an over-estimate of the
        error of ``integral``).

    Examples
    --------
    A resonance, ``1 / ((1 - f^2)^2 + (0.01 f)^2)`` over [0.5, 2] (peak 1e4 at f = 1):

    >>> g = lambda f: (1.0 / ((1 - f**2) ** 2 + (0.01 * f) ** 2))[:, None]
    >>> I, err = band_integrals(g, [[0.5, 2.0]], breakpoints=[1.0, 0.995, 1.005])
    >>> from scipy.integrate import quad
    >>> ref = quad(lambda f: g(np.array([f]))[0, 0], 0.5, 2.0, points=[1.0], epsabs=0, epsrel=1e-13, limit=500)[0]
    >>> bool(abs(I[0, 0] / ref - 1) < 1e-12), bool(err[0, 0] <= 1e-11 * I[0, 0])
    (True, True)
    """
    bands = np.asarray(bands, dtype=float).reshape(-1, 2)
    if not np.all(bands[:, 0] < bands[:, 1]):
        raise HarmonicError("bands need f_lo < f_hi")
    iv, owner = _initial(bands, breakpoints, pieces)
    B = bands.shape[0]
    done_val, done_err, done_owner = [], [], []
    for _ in range(max_passes):
        whole, halves = _rules(func, iv)
        err = np.abs(halves - whole)
        q = halves.shape[1]
        total = np.zeros((B, q))
        total_err = np.zeros((B, q))
        for arr, e, o in [(halves, err, owner)] + list(zip(done_val, done_err, done_owner)):
            np.add.at(total, o, arr)
            np.add.at(total_err, o, e)
        allowed = np.maximum(rtol * np.abs(total), abs_floor)          # (B, q)
        bad = total_err > allowed                                       # (B, q)
        if not bad.any() or iv.shape[0] * 2 > max_intervals:
            done_val.append(halves), done_err.append(err), done_owner.append(owner)
            break
        counts = np.bincount(np.concatenate([owner, *done_owner]), minlength=B)
        share = allowed / np.maximum(counts, 1)[:, None]
        split = np.any((err > share[owner]) & bad[owner], axis=1)
        keep = ~split
        done_val.append(halves[keep]), done_err.append(err[keep]), done_owner.append(owner[keep])
        lo, hi = iv[split, 0], iv[split, 1]
        mid = 0.5 * (lo + hi)
        iv = np.concatenate([np.stack([lo, mid], -1), np.stack([mid, hi], -1)])
        owner = np.concatenate([owner[split], owner[split]])
        if iv.shape[0] == 0:
            break
    else:                                   # out of passes: count the last split intervals once more
        whole, halves = _rules(func, iv)
        done_val.append(halves), done_err.append(np.abs(halves - whole)), done_owner.append(owner)
    q = done_val[0].shape[1]
    total = np.zeros((B, q))
    total_err = np.zeros((B, q))
    for arr, e, o in zip(done_val, done_err, done_owner):
        np.add.at(total, o, arr)
        np.add.at(total_err, o, e)
    return total, total_err
