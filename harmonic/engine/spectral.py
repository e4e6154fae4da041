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

__all__ = ["band_integrals", "modal_band_moments", "NODES", "RTOL"]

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


def _log_ratio(lam, a, b):
    """``log((i b - lam) / (i a - lam))`` (..., s) as ``log1p(i (b - a) / (i a - lam))``: accurate for narrow bands.

    Real part ``log1p(2 Re w + |w|^2) / 2``; imaginary part, the change of argument, as
    ``atan2(sigma (b - a), sigma^2 + (b - w_k)(a - w_k))`` (``lam = -sigma + i w_k``): in (0, pi) for a
    band across the mode, and accurate however small sigma is.
    """
    w = 1j * (b - a) / (1j * a - lam)
    re = 0.5 * np.log1p(2.0 * w.real + w.real ** 2 + w.imag ** 2)
    sigma, wk = -lam.real, lam.imag
    im = np.arctan2(sigma * (b - a), sigma * sigma + (b - wk) * (a - wk))
    return re + 1j * im, im


def _mode_kernel(lam, a, b):
    """``M_kl = int_a^b dw / ((i w - lam_k) conj(i w - lam_l))`` (B, s, s) and ``J_k = int dw / (i w - lam_k)`` (B, s).

    Partial fractions: ``M_kl = i (L_k - conj L_l) / (lam_k + conj lam_l)`` with ``L = log((ib - lam)/(ia - lam))``;
    on the diagonal ``M_kk = (change of argument) / sigma_k``, and where that argument is small its series
    ``(b - a) / (sigma^2 + (b - w_k)(a - w_k))`` (the undamped limit of a mode outside the band).
    """
    L, darg = _log_ratio(lam[None, :], a[:, None], b[:, None])          # (B, s)
    J = -1j * L
    den = lam[:, None] + np.conj(lam)[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        M = 1j * (L[:, :, None] - np.conj(L)[:, None, :]) / den[None]
    sigma, wk = -lam.real, lam.imag
    q = sigma * sigma + (b[:, None] - wk) * (a[:, None] - wk)
    x = sigma * (b - a)[:, None] / np.where(q != 0, q, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        diag = np.where((np.abs(x) < 1e-4) & (q > 0), (b - a)[:, None] / q * (1.0 - x * x / 3.0), darg / sigma)
    idx = np.arange(lam.size)
    M[:, idx, idx] = diag
    return M, J


def _hermitian_poles(lam, V, mck):
    """The poles of the modes of ``M z'' + C z' + K z`` from ``phi^H (lam^2 M + lam C + K) phi = 0`` (phi: z-part).

    For real symmetric M, C, K the three forms are real, so ``Re lam = -phi^H C phi / (2 phi^H M phi)`` to the
    relative accuracy of phi, where ``eig`` leaves an absolute error of ``eps ||A||`` in Re lam (of ~1e-9
    relative at a damping ratio of 1e-6). Overdamped and filter modes (no z-part) are kept.
    """
    m, C, K = mck
    n = m.size
    phi = V[:n]
    mh = np.einsum("ik,i,ik->k", np.conj(phi), m, phi).real
    ch = np.einsum("ik,ij,jk->k", np.conj(phi), C, phi).real
    kh = np.einsum("ik,ij,jk->k", np.conj(phi), K, phi).real
    out = lam.copy()
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = ch / (2.0 * mh)
        disc = kh / mh - sigma * sigma
    ok = (mh > 1e-12 * np.abs(phi).max() ** 2 * m.max()) & (disc > 0) & (np.abs(lam.imag) > 0)
    out[ok] = -sigma[ok] + 1j * np.sign(lam.imag[ok]) * np.sqrt(disc[ok])
    return out


def modal_band_moments(A, b, C, D, pairs, bands, *, second_order=None):
    """``int_band Re(G_p conj(G_q)) df`` per band in closed form, for outputs ``y = C x + D F`` of ``x' = A x + b F``.

    ``G_p(i w) = D_p + sum_k g_pk / (i w - lam_k)`` (modal expansion, ``g = (C V) diag(V^-1 b)``); each
    product integrates in partial fractions (:func:`_mode_kernel`), exactly for any damping however light:
    the pole of a nearly undamped mode contributes ``|g|^2 (change of argument) / sigma``, ``~ pi |g|^2 / sigma``.

    Parameters
    ----------
    A : ndarray (s, s), b : ndarray (s,)
        A stable system (every ``Re lam < 0``).
    C : ndarray (p, s), D : ndarray (p,)
        Outputs.
    pairs : ndarray (q, 2), int
        Output pairs (p, q).
    bands : ndarray (B, 2)
        [f_lo, f_hi] [Hz].
    second_order : (m (n,), C (n, n), K (n, n)), optional, keyword-only
        When the first ``2n`` states are ``[z, z']`` of ``diag(m) z'' + C z' + K z``: the poles of its modes
        from their Hermitian forms (:func:`_hermitian_poles`), accurate however light the damping.

    Returns
    -------
    (integral (B, q), bound (B, q)) or None
        ``bound``: rounding-error bound, 64 eps cond(V) times the sum of the moduli of the terms. None where the
        eigenvectors are ill-conditioned or two modes nearly coincide (use :func:`band_integrals`).

    Examples
    --------
    One mass, ``G = 1 / (k - m w^2 + i w c)`` (displacement): against adaptive quadrature.

    >>> m, c, k = 1.0, 1e-3, 400.0
    >>> A = np.array([[0.0, 1.0], [-k / m, -c / m]]); b = np.array([0.0, 1.0 / m])
    >>> I, bound = modal_band_moments(A, b, np.array([[1.0, 0.0]]), np.zeros(1), np.array([[0, 0]]),
    ...                               np.array([[2.0, 5.0]]))
    >>> g = lambda f: (1.0 / np.abs(k - m * (2 * np.pi * f) ** 2 + 2j * np.pi * f * c) ** 2)[:, None]
    >>> ref, err = band_integrals(g, [[2.0, 5.0]], breakpoints=[np.sqrt(k / m) / (2 * np.pi)])
    >>> bool(abs(I[0, 0] / ref[0, 0] - 1) < 1e-10), bool(bound[0, 0] < 1e-12 * I[0, 0])
    (True, True)
    """
    from scipy.linalg import matrix_balance

    A = np.asarray(A, dtype=float)
    Ab, Tb = matrix_balance(A)
    lam, V = np.linalg.eig(Ab)
    cond = np.linalg.cond(V)
    if cond > 1e6:
        return None
    den = np.abs(lam[:, None] + np.conj(lam)[None, :])
    off = ~np.eye(lam.size, dtype=bool)
    if np.any(off & (den < 1e-6 * np.abs(lam)[:, None])):
        return None
    V = Tb @ V
    if second_order is not None:
        lam = _hermitian_poles(lam, V, tuple(np.asarray(x, dtype=float) for x in second_order))
    r = np.linalg.solve(V, np.asarray(b, dtype=float).astype(complex))
    g = (np.asarray(C, dtype=float) @ V) * r                          # (p, s)
    Dv = np.asarray(D, dtype=float)
    bands = np.asarray(bands, dtype=float).reshape(-1, 2)
    a, bb = 2 * np.pi * bands[:, 0], 2 * np.pi * bands[:, 1]
    M, J = _mode_kernel(lam, a, bb)
    P, Q = np.asarray(pairs)[:, 0], np.asarray(pairs)[:, 1]
    gp, gq = g[P], np.conj(g[Q])                                      # (q, s)
    width = (bb - a)[:, None]
    t0 = Dv[P] * Dv[Q] * width                                        # (B, q)
    t1 = Dv[Q] * np.einsum("qk,bk->bq", gp, J) + Dv[P] * np.einsum("qk,bk->bq", gq, np.conj(J))
    t2 = np.einsum("qk,bkl,ql->bq", gp, M, gq)
    total = (t0 + t1.real + t2.real) / (2 * np.pi)
    size = (np.abs(t0) + np.abs(Dv[Q]) * np.einsum("qk,bk->bq", np.abs(gp), np.abs(J))
            + np.abs(Dv[P]) * np.einsum("qk,bk->bq", np.abs(gq), np.abs(J))
            + np.einsum("qk,bkl,ql->bq", np.abs(gp), np.abs(M), np.abs(gq))) / (2 * np.pi)
    return total, 64 * np.finfo(float).eps * max(cond, 1.0) * size
