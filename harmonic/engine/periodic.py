"""Exact periodic states and windows from rest under a piecewise exponential-polynomial force.

The system is written in first order, ``x' = A x + b F(t)`` (``x = [z, v, x_w]``:
displacements, velocities and the states of an output filter such as the Wh
weighting), and the force is periodic with period ``P``, analytic on each piece
of a period: on the piece that starts at ``s_i`` and lasts ``L_i``,

    F(s_i + t) = Re sum_m a_m t^{p_m} e^{mu_m t},     0 <= t < L_i,   p_m in {0, 1}.

That covers every built-in pulse shape exactly (rectangular: a constant;
triangular: two linear pieces; half-sine: ``P sin(pi t / w) = Re(-i P e^{i pi t / w})``;
the gap between pulses: no term) and a harmonic sum on one piece
(``Im(F_k e^{i k w0 t}) = Re(-i F_k e^{i k w0 t})``, with ``mu = i k w0``).

Derivation
----------
With ``A = V diag(lambda) V^{-1}`` and modal coordinates ``u = V^{-1} x``, each mode
obeys ``u_j' = lambda_j u_j + r_j F(t)``, ``r = V^{-1} b``, and over a piece, from the
state ``u_i`` at its start,

    u_j(s_i + t) = e^{lambda_j t} u_ij + r_j sum_m a_m G(lambda_j, mu_m, p_m, t),
    G(lambda, mu, p, t) = int_0^t e^{lambda (t - s)} s^p e^{mu s} ds
                        = t e^{lambda t} phi1(z)                          (p = 0)
                        = t^2 e^{lambda t} psi(z),  psi(z) = int_0^1 u e^{z u} du   (p = 1),

``z = (mu - lambda) t``, ``phi1(z) = (e^z - 1) / z``. These are the secular terms in
closed form: at an exact resonance ``mu = lambda``, ``G = t e^{lambda t}`` (``t^2/2 e^{lambda t}``),
and near one nothing cancels (the functions are evaluated in the form whose
exponent has a non-positive real part, :func:`convolution`; where ``|z| >= 1/64`` at the
piece's end the split ``(e^{mu t} - e^{lambda t}) / (mu - lambda)`` is used: its cancellation
costs at most ``64 eps`` (1.4e-14) of the piece's response, ``|G| ~ min(L, 1 / |mu - lambda|)``,
and it costs a matrix product instead of a transcendental per node, mode and term).

Chaining the pieces from ``u = 0`` at the period start gives the response from
rest over one period, ``q(t)``, and its end ``c = q(P)``; then

- periodic state (``x(P) = x(0)``): ``u*_j = c_j / (1 - e^{lambda_j P})``, with
  ``1 - e^{lambda P} = -expm1(lambda P)`` (no cancellation), and
  ``x(t) = Re V (e^{lambda t} u* + q(t))``;
- from rest: period ``p`` starts at ``u_p`` with ``u_0 = 0``, ``u_{p+1} = e^{lambda P} u_p + c``
  (a recursion, exact at a resonance where ``u*`` does not exist), and
  ``x(pP + t) = Re V (e^{lambda t} u_p + q(t))``.

Every integrand (a power product, its square, a filter output's square) is then a
finite sum of terms ``t^a e^{(mu + lambda + ...) t}`` on each piece: an entire
function there. The composite Gauss-Legendre rule with :data:`NODES` nodes on
panels of at most :data:`CYCLES` oscillations (or e-foldings) of the fastest term
of the integrand, ``max(4 |mu|, d_j |lambda_j|)`` with ``d_j`` the integrand's degree in
mode j (4 for a squared power product; 2 for a filter mode that enters only a squared
filter output, the ``degree=`` option), the modes decayed below ``e^{-40}`` left out once
they have (:func:`panels`), integrates each piece to rounding: 32 nodes integrate
``e^{i w x}`` on [-1, 1] to 2e-14 for ``|w|`` up to 30, and a panel holds ``|w| <= 8 pi``.
The products of the stacked small matrices run with one BLAS thread (OpenBLAS's own
threads, waiting for each other on 2 busy cores, made one of them 64 ms instead of
0.08 ms), and each state matrix's balanced diagonal form is kept (:data:`MODAL_CACHE`).
Periods of a window after the transient has decayed below 1e-17 of the periodic
state contribute exactly the periodic integral (counted, not computed).

Where the eigenvectors are ill-conditioned (nearly repeated eigenvalues,
``cond(V) > 1e4`` after balancing) the same quantities come from matrix
exponentials of the system augmented with the force's own generator (Van Loan:
``[[A, b h^T], [0, S]]``, ``F = h^T w``, ``w' = S w``), no eigenvectors needed.
"""

from __future__ import annotations

import contextlib
import functools
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ..errors import HarmonicError
from .blas import blas_threads

__all__ = ["Piece", "Forcing", "convolution", "panels", "periodic_integrals", "window_integrals",
           "Resonance", "NODES", "CYCLES", "RESONANCE", "MAX_NODE_PERIODS", "MODAL_CACHE",
           "MODAL_CACHE_BYTES", "one_blas_thread"]

#: Gauss-Legendre nodes per panel.
NODES = 32
#: Largest number of oscillations (or e-foldings / 2 pi) of the fastest term of an integrand on one panel.
CYCLES = 8.0
#: A periodic state is refused where ``|1 - e^{lambda P}| < RESONANCE |lambda| P`` for a mode: a resonance so
#: sharp that the double-precision inputs do not determine the periodic response to 1e-10 (undamped, or
#: damped below ~1e-6 of critical exactly on a harmonic).
RESONANCE = 1e-6
#: Largest (periods with a live transient) x (nodes per period) of a window; beyond it, refused.
MAX_NODE_PERIODS = 4e8
_TINY = 1e-17
_DEAD = 40.0                          # a mode has decayed below e^-40 after t = _DEAD / decay
_GX, _GW = np.polynomial.legendre.leggauss(NODES)
_WELL = 1e4
_SPLIT = 1.0 / 64                     # |mu - lam| L from which the split form of G is used (see the docstring)
_PRESENT = 1e-12                      # a mode's component in a state below this of its largest: absent there
_CHUNK = 4096                         # nodes per evaluation chunk


@dataclass(frozen=True)
class Piece:
    """One analytic piece of a period: ``F(s + t) = Re sum_m a_m t^{p_m} e^{mu_m t}`` for ``0 <= t < length``.

    Parameters
    ----------
    length : float
        L [s], > 0.
    a : ndarray, shape (M,), complex
        Coefficients [N].
    p : ndarray, shape (M,), int
        Powers of t, 0 or 1.
    mu : ndarray, shape (M,), complex
        Exponents [1/s] (purely imaginary or 0 for the built-in forces).

    Examples
    --------
    >>> half = Piece(0.004, np.array([-500j]), np.array([0]), np.array([1j * np.pi / 0.004]))
    >>> float(half.force(np.array([0.002]))[0])
    500.0
    """

    length: float
    a: np.ndarray
    p: np.ndarray
    mu: np.ndarray

    def force(self, t) -> np.ndarray:
        """F at local times ``t`` (N,) [s] -> (N,)."""
        t = np.asarray(t, dtype=float)[:, None]
        if self.a.size == 0:
            return np.zeros(t.shape[0])
        return np.real((self.a * t ** self.p * np.exp(self.mu * t)).sum(axis=1))

    @property
    def rate(self) -> float:
        """``max |mu|`` [1/s] (0 without terms)."""
        return float(np.abs(self.mu).max()) if self.mu.size else 0.0


@dataclass(frozen=True)
class Forcing:
    """A periodic force: the pieces of one period, in order; the period is the sum of their lengths.

    Examples
    --------
    >>> f = Forcing.harmonic(2 * np.pi, np.array([1]), np.array([3.0 + 0j]), 1.0)
    >>> f.period, float(f.force(np.array([0.25]))[0])
    (1.0, 4.0)
    """

    pieces: tuple

    @property
    def period(self) -> float:
        return float(sum(p.length for p in self.pieces))

    @property
    def starts(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum([p.length for p in self.pieces])[:-1]])

    def force(self, tau) -> np.ndarray:
        """F at times ``tau`` (N,) within one period [s]."""
        tau = np.asarray(tau, dtype=float)
        out = np.zeros(tau.shape)
        for s, piece in zip(self.starts, self.pieces):
            inside = (tau >= s) & (tau < s + piece.length)
            if inside.any():
                out[inside] = piece.force(tau[inside] - s)
        return out

    @classmethod
    def harmonic(cls, w0: float, k, F, mean: float = 0.0) -> "Forcing":
        """``mean + sum_k Im(F_k e^{i k w0 t})`` on one piece of length ``2 pi / w0``."""
        k = np.asarray(k, dtype=float)
        F = np.asarray(F, dtype=complex)
        a = np.concatenate([-1j * F, [mean] if mean else []]).astype(complex)
        mu = np.concatenate([1j * w0 * k, [0.0] if mean else []]).astype(complex)
        return cls((Piece(2.0 * math.pi / w0, a, np.zeros(a.size, dtype=int), mu),))


# ------------------------------------------------------------------------------------------ closed forms
def _phi1(z):
    """``phi1(z) = (e^z - 1) / z`` (complex), accurate near 0: ``e^{z/2} sinh(z/2) / (z/2)`` for |z| < 1.

    Examples
    --------
    >>> bool(abs(_phi1(np.array([1e-9j]))[0] - (1 + 0.5e-9j)) < 1e-15), complex(_phi1(np.array([0j]))[0])
    (True, (1+0j))
    """
    z = np.asarray(z, dtype=complex)
    out = np.empty_like(z)
    small = np.abs(z) < 1.0
    w = 0.5 * z[small]
    nz = w != 0
    val = np.ones_like(w)
    val[nz] = np.sinh(w[nz]) / w[nz]
    out[small] = np.exp(w) * val
    zb = z[~small]
    out[~small] = (np.exp(zb) - 1.0) / zb
    return out


def _psi(z):
    """``psi(z) = int_0^1 u e^{z u} du = ((z - 1) e^z + 1) / z^2``, accurate for Re z <= 0 (Taylor for |z| < 1)."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 1.0
    out = np.empty_like(z)
    zs = z[small]
    acc, term = np.zeros_like(zs), np.ones_like(zs)
    for k in range(25):                             # sum_k z^k / (k! (k + 2)), |z| < 1: 1 / 25! left out
        acc += term / (k + 2)
        term = term * zs / (k + 1)
    out[small] = acc
    zb = z[~small]
    out[~small] = ((zb - 1.0) * np.exp(zb) + 1.0) / (zb * zb)
    return out


def _phi2(z):
    """``phi2(z) = int_0^1 (1 - u) e^{z u} du = (e^z - 1 - z) / z^2``, accurate for Re z <= 0."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 1.0
    out = np.empty_like(z)
    zs = z[small]
    acc, term = np.zeros_like(zs), np.full_like(zs, 0.5)
    for k in range(25):                             # sum_k z^k / (k + 2)!
        acc += term
        term = term * zs / (k + 3)
    out[small] = acc
    zb = z[~small]
    out[~small] = (_phi1(zb) - 1.0) / zb
    return out


def convolution(lam, mu, p, t):
    """``G = int_0^t e^{lam (t - s)} s^p e^{mu s} ds``, p in {0, 1}, exact at and near ``mu = lam`` (broadcast).

    Evaluated as ``t e^{lam t} phi1(z)`` / ``t^2 e^{lam t} psi(z)`` with ``z = (mu - lam) t`` where
    ``Re z <= 0``, else as ``t e^{mu t} phi1(-z)`` / ``t^2 e^{mu t} phi2(-z)`` (``s -> t - s``):
    the exponentials and the phi functions stay bounded, nothing cancels.

    Examples
    --------
    At resonance the secular term ``t e^{lam t}``; off it ``(e^{mu t} - e^{lam t}) / (mu - lam)``:

    >>> bool(complex(convolution(2j, 2j, 0, 1.5)) == 1.5 * np.exp(3j))
    True
    >>> lam, mu = -0.3 + 2j, 5j
    >>> bool(abs(convolution(lam, mu, 0, 1.5) - (np.exp(mu * 1.5) - np.exp(lam * 1.5)) / (mu - lam)) < 1e-15)
    True
    """
    lam, mu, p, t = np.broadcast_arrays(np.asarray(lam, complex), np.asarray(mu, complex), np.asarray(p),
                                        np.asarray(t, float))
    z = (mu - lam) * t
    left = z.real <= 0
    zz = np.where(left, z, -z)
    base = np.exp(np.where(left, lam, mu) * t)
    one = p == 0
    out = np.empty(z.shape, dtype=complex)
    if one.any():
        out[one] = t[one] * base[one] * _phi1(zz[one])
    two = ~one
    if two.any():
        f = np.where(left[two], _psi(zz[two]), _phi2(zz[two]))
        out[two] = t[two] ** 2 * base[two] * f
    return out


# ------------------------------------------------------------------------------------------ quadrature rule
def panels(lam, rate: float, length: float, *, degree=None) -> list:
    """Segments ``(start, panel length, count)`` covering ``[0, length]`` with panels of at most :data:`CYCLES`
    oscillations (or e-foldings / 2 pi) of ``max(4 rate, degree_j |lam_j|)``, the fastest term of the integrand.

    ``lam`` (..., s): the eigenvalues of every model of the batch; a mode counts until it has decayed below
    ``e^-40`` (``t > 40 / (-Re lam)``), so the fast poles of a filter shorten only the first panels.
    ``degree`` (..., s): the integrand's degree in each mode (default 4: a squared power product); a
    product of ``d`` signals has the exponents ``lam_1 + ... + lam_d``, at most ``d max |lam|``.

    Examples
    --------
    >>> panels(np.array([-1.0 + 10j]), 0.0, 1.0)
    [(0.0, 1.0, 1)]
    """
    lam = np.asarray(lam, dtype=complex).ravel()
    size = np.abs(lam) * (4.0 if degree is None else np.asarray(degree, dtype=float).ravel())
    decay = -lam.real
    with np.errstate(divide="ignore"):
        dies = np.where(decay > 0, _DEAD / np.where(decay > 0, decay, 1.0), np.inf)
    order = np.argsort(dies)
    dies, size, decay = dies[order], size[order], decay[order]
    alive_max = np.maximum.accumulate(size[::-1])[::-1]            # fastest rate alive after each death
    out = []
    t, i = 0.0, 0
    span = 2.0 * math.pi * CYCLES
    while t < length:
        while i < dies.size and dies[i] < np.inf and (dies[i] - t) * decay[i] <= 0.5:   # dead by t within e^0.5
            i += 1                                                  # (the same mode of several models: one death)
        rho = max(4.0 * rate, alive_max[i] if i < dies.size else 0.0)
        stop = min(length, dies[i] if i < dies.size else np.inf)
        count = max(1, int(math.ceil((stop - t) * rho / span * (1 - 1e-12))))
        out.append((t, (stop - t) / count, count))
        t = stop
    return out


def _points(segments):
    """Gauss-Legendre nodes (N,) and weights (N,) on the segments' panels."""
    y = 0.5 * (_GX + 1.0)
    ts, ws = [], []
    for start, h, count in segments:
        tp = start + h * np.arange(count)                              # (P,)
        ts.append((tp[:, None] + h * y).ravel())
        ws.append(np.broadcast_to(0.5 * h * _GW, (count, NODES)).ravel())
    return np.concatenate(ts), np.concatenate(ws)


# ------------------------------------------------------------------------------------------ representations
#: State matrices whose diagonal form is kept (least recently used dropped first): a model's is computed once.
MODAL_CACHE = 256
#: Most bytes of diagonal forms kept (a 200-point model's takes about 8 MB).
MODAL_CACHE_BYTES = 64 * 2 ** 20
_MODAL: OrderedDict = OrderedDict()
_MODAL_LOCK = threading.Lock()
_MODAL_BYTES = [0]


def _decompose(A):
    """``(lam, V, V^-1, cond_1 well, |V_b| / column max)`` of one state matrix (s, s), balanced first, kept.

    ``A = D A_b D^-1`` (``D`` powers of 2, no permutation), ``A_b = V_b diag(lam) V_b^-1``, ``V = D V_b``; the
    arrays are shared between calls (read-only), keyed by the bytes of ``A``.
    """
    key = (A.shape, A.tobytes())
    with _MODAL_LOCK:
        hit = _MODAL.get(key)
        if hit is not None:
            _MODAL.move_to_end(key)
            return hit[:-1]
    from scipy.linalg import matrix_balance

    Ab, (d, _) = matrix_balance(A, permute=False, separate=True)
    lam, Vb = np.linalg.eig(Ab)
    Vbi = np.linalg.inv(Vb)
    cond = np.abs(Vb).sum(axis=0).max() * np.abs(Vbi).sum(axis=0).max()      # cond_1(V_b)
    mag = np.abs(Vb)
    out = (lam, d[:, None] * Vb, Vbi / d[None, :], bool(cond < _WELL), mag / mag.max(axis=0, keepdims=True))
    for x in out:
        if isinstance(x, np.ndarray):
            x.flags.writeable = False
    size = sum(x.nbytes for x in out if isinstance(x, np.ndarray)) + len(key[1])
    with _MODAL_LOCK:
        if key not in _MODAL and size <= MODAL_CACHE_BYTES:
            _MODAL[key] = out + (size,)
            _MODAL_BYTES[0] += size
            while len(_MODAL) > MODAL_CACHE or _MODAL_BYTES[0] > MODAL_CACHE_BYTES:
                _MODAL_BYTES[0] -= _MODAL.popitem(last=False)[1][-1]
    return out


class _Modal:
    """Diagonal form of a batch of state matrices (balanced first, :func:`_decompose`); ``well`` per model."""

    def __init__(self, A):
        parts = [_decompose(np.ascontiguousarray(a)) for a in A]
        self.lam = np.stack([p[0] for p in parts])                  # (B, s)
        self.V = np.stack([p[1] for p in parts])                    # (B, s, s)
        self.Vi = np.stack([p[2] for p in parts])
        self.well = np.array([p[3] for p in parts])
        self._rel = np.stack([p[4] for p in parts])

    def degree(self, states):
        """The integrand's degree in each mode (B, s) from its degree in each state ``states`` (s,) or None.

        A mode counts in a state where its (balanced) eigenvector's component exceeds :data:`_PRESENT` of its
        largest: the modes of a filter downstream of the body are absent from the body's states.
        """
        if states is None:
            return None
        present = self._rel > _PRESENT                                        # (B, s states, s modes)
        deg = np.broadcast_to(np.asarray(states, dtype=float), self._rel.shape[:2])[:, :, None]
        return np.where(present, deg, 0.0).max(axis=1)


class _Nodes:
    """The nodes of a rule on ``[0, length]`` of the period (pieces clipped): q(t), e^{lam t}, F(t) there.

    Each piece's nodes are followed by its end, a node of weight 0 (the state chained to the next piece).
    On a piece, ``e^{lam t}`` is one exponential per panel start and per node offset
    (``e^{lam (t_p + h y_i)} = e^{lam t_p} e^{lam h y_i}``), and the particular response
    ``r_j sum_m a_m G(lam_j, mu_m, p_m, t)`` is the split form ``(e^{mu t} - e^{lam t}) / (mu - lam)``
    where ``|mu - lam| L >= 1/64`` (one product), :func:`convolution` elsewhere.

    Attributes: ``tau`` (N,) [s], ``w`` (N,), ``q`` (B, N, s) the modal response from rest at the period
    start, ``E`` (B, N, s) ``e^{lam tau}``, ``f`` (N,) the force, ``end`` (B, s) q at the end of the last
    piece used (``q(P)`` where ``length`` covers the period).
    """

    def __init__(self, forcing: Forcing, lam, r, length: float, degree=None):
        B, s = lam.shape
        y = 0.5 * (_GX + 1.0)
        used = [(st, pc, min(pc.length, length - st)) for st, pc in zip(forcing.starts, forcing.pieces)
                if st < length]
        plans = [panels(lam, pc.rate, L, degree=degree) for _, pc, L in used]
        sizes = [sum(c for _, _, c in seg) * NODES + 1 for seg in plans]
        N = sum(sizes)
        E = np.empty((B, N, s), dtype=complex)
        q = np.empty((B, N, s), dtype=complex)
        tau, w, f = np.empty(N), np.zeros(N), np.empty(N)
        u = np.zeros((B, s), dtype=complex)                           # q at the piece start
        at = np.ones((B, s), dtype=complex)                           # e^{lam start}
        lo = 0
        for (start, pc, L), seg, size in zip(used, plans, sizes):
            sl = slice(lo, lo + size)
            t = np.empty(size)
            k = lo
            for s0, h, count in seg:                                   # e^{lam t} on the panels, then the end
                tp = s0 + h * np.arange(count)
                t[k - lo:k - lo + count * NODES] = (tp[:, None] + h * y).ravel()
                w[k:k + count * NODES] = np.broadcast_to(0.5 * h * _GW, (count, NODES)).ravel()
                Ep = np.exp(lam[:, :, None] * tp[None, None, :])       # (B, s, P)
                inner = np.exp(lam[:, :, None] * (h * y)[None, None, :])   # (B, s, NODES)
                E[:, k:k + count * NODES] = (Ep[:, :, :, None] * inner[:, :, None, :]).reshape(B, s, -1) \
                    .transpose(0, 2, 1)
                k += count * NODES
            t[-1] = pc.length
            E[:, lo + size - 1] = np.exp(lam * pc.length)
            tau[sl] = start + t
            f[sl] = pc.force(t)
            qs = q[:, sl]
            if pc.a.size:
                diff = pc.mu[None, :, None] - lam[:, None, :]           # (B, M, s)
                split = (pc.p[None, :, None] == 0) & (np.abs(diff) * pc.length >= _SPLIT)
                coef = np.divide(pc.a[None, :, None], diff, out=np.zeros(diff.shape, dtype=complex), where=split)
                em = np.exp(np.outer(t, pc.mu))                          # (n, M)
                np.matmul(em, coef, out=qs)
                qs -= E[:, sl] * coef.sum(axis=1)[:, None, :]
                if not split.all():
                    bi, mi, si = np.nonzero(~split)
                    G = convolution(lam[bi, si][None, :], pc.mu[mi][None, :], pc.p[mi][None, :], t[:, None])
                    G *= pc.a[mi][None, :]
                    for j in range(bi.size):                            # few (model, mode, term) triples
                        qs[bi[j], :, si[j]] += G[:, j]
                qs *= r[:, None, :]
            else:
                qs[...] = 0.0
            qs += E[:, sl] * u[:, None, :]
            u = qs[:, -1].copy()
            end = E[:, lo + size - 1].copy()
            E[:, sl] *= at[:, None, :]
            at = at * end
            lo += size
        self.tau, self.w, self.q, self.E, self.f = tau, w, q, E, f
        self.end = u


def _resonance(lam, P, which="steady"):
    """Indices (model, mode) where ``|1 - e^{lam P}| < RESONANCE |lam| P`` (see :data:`RESONANCE`)."""
    d = np.abs(np.expm1(lam * P))
    bad = d < RESONANCE * np.maximum(np.abs(lam) * P, 1e-300)
    return np.argwhere(bad)


@dataclass(frozen=True)
class Resonance:
    """The mode that makes a periodic state undetermined: model index, eigenvalue, harmonic number."""

    model: int
    eigenvalue: complex
    harmonic: int

    @property
    def frequency(self) -> float:
        """Undamped natural frequency |lambda| / 2 pi [Hz]."""
        return abs(self.eigenvalue) / (2 * math.pi)

    @property
    def damping_ratio(self) -> float:
        return -self.eigenvalue.real / abs(self.eigenvalue)

    def message(self, name: str = "") -> str:
        who = f"{name}: " if name else ""
        return (f"{who}no periodic steady state: the mode at {self.frequency:.6g} Hz (damping ratio "
                f"{self.damping_ratio:.3g}) is resonant with harmonic {self.harmonic} of the excitation "
                f"(undamped, or too lightly damped to be determined in double precision); add damping, or use "
                f"window=T")


def _dense_nodes(A, b, forcing, length):
    """The ill-conditioned fallback: real states from rest and e^{A t} at the nodes by matrix exponentials."""
    from scipy.linalg import expm

    s = A.shape[0]
    lam = np.linalg.eigvals(A)[None]
    taus, wts, xs, Es, fs = [], [], [], [], []
    x = np.zeros(s)
    Eacc = np.eye(s)
    for start, piece in zip(forcing.starts, forcing.pieces):
        if start >= length:
            break
        L = min(piece.length, length - start)
        t, w = _points(panels(lam, piece.rate, L))
        M = piece.a.size
        # generator: w_m' = mu_m w_m (+ w_{m'} for a t e^{mu t} term), F = Re(sum of the value states)
        r = M + int(np.sum(piece.p == 1))
        G = np.zeros((s + r, s + r), dtype=complex)
        G[:s, :s] = A
        w0 = np.zeros(s + r, dtype=complex)
        j = s
        for a, p, mu in zip(piece.a, piece.p, piece.mu):
            G[j, j] = mu
            G[:s, j] = b * 0.5            # Re(a e) = (a e + conj) / 2: the conjugate adds the rest
            if p == 0:
                w0[j] = a
                j += 1
            else:
                G[j + 1, j + 1] = mu
                G[j, j + 1] = 1.0
                w0[j + 1] = a
                j += 2
        Gc = G.copy()
        # value states of conj terms are the conjugates: x' = A x + b Re(sum) -> use 2 Re of half
        out_x, out_E = [], []
        for lo in range(0, t.size, _CHUNK):
            Et = expm(Gc[None] * t[lo:lo + _CHUNK, None, None])
            xx = Et[:, :s, s:] @ w0[s:]
            out_x.append(2.0 * xx.real)
            out_E.append(Et[:, :s, :s].real)
        xq = np.concatenate(out_x)
        E = np.concatenate(out_E)
        xs.append(np.einsum("nij,j->ni", E, x) + xq)
        Es.append(np.einsum("nij,jk->nik", E, Eacc))
        taus.append(start + t), wts.append(w), fs.append(piece.force(t))
        Eend = expm(Gc * piece.length)
        x = Eend[:s, :s].real @ x + 2.0 * (Eend[:s, s:] @ w0[s:]).real
        Eacc = Eend[:s, :s].real @ Eacc
    return (np.concatenate(taus), np.concatenate(wts), np.concatenate(xs), np.concatenate(Es),
            np.concatenate(fs), x, Eacc)


# ------------------------------------------------------------------------------------------ integrals
_DEPTH = threading.local()


@contextlib.contextmanager
def one_blas_thread():
    """One BLAS thread for the block (:func:`harmonic.engine.blas.blas_threads`), re-entrant: a nested block
    costs nothing (switching the library's thread count costs about 0.1 ms each way).

    The engine's products are of small stacked matrices, on which OpenBLAS's own threads wait for each
    other (measured up to 700x slower at load 5 on 2 cores).

    Examples
    --------
    >>> with one_blas_thread():
    ...     with one_blas_thread():
    ...         x = np.ones((2, 3)) @ np.ones(3)
    >>> x.tolist()
    [3.0, 3.0]
    """
    depth = getattr(_DEPTH, "n", 0)
    _DEPTH.n = depth + 1
    try:
        if depth:
            yield
        else:
            with blas_threads(1):
                yield
    finally:
        _DEPTH.n = depth


def _one_blas_thread(fn):
    """Run ``fn`` within :func:`one_blas_thread`."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with one_blas_thread():
            return fn(*args, **kwargs)
    return wrapper


def _of_members(integrand, members, B: int):
    """The integrand of the batch members ``members`` (the rows of the states it is given).

    An integrand whose coefficients differ per member takes the keyword ``members`` (their batch indices)
    and is handed them where the batch is split (the modal members, each dense one); one that takes no
    such keyword is the same for every member and is called as it is.
    """
    import inspect

    members = np.asarray(members)
    if members.size == B and (members == np.arange(B)).all():
        return integrand
    try:
        takes = "members" in inspect.signature(integrand).parameters
    except (TypeError, ValueError):
        takes = False
    return (lambda x, f: integrand(x, f, members=members)) if takes else integrand


def _integrate(integrand, x, f, w, B):
    """``sum_n w_n g(x_n, f_n)`` -> (B, q); x (B, N, s) real."""
    g = integrand(x, np.broadcast_to(f, x.shape[:2]))
    return w @ g


@_one_blas_thread
def periodic_integrals(A, b, integrand, forcing: Forcing, *, name=None, degree=None):
    """``int_0^P g(x(t), F(t)) dt`` over one period of the periodic state, (B, q).

    Parameters
    ----------
    A : ndarray, shape (B, s, s)
        State matrices (stable) of a batch of models.
    b : ndarray, shape (B, s)
        Input vectors of the force.
    integrand : callable
        ``integrand(x, f)`` with states ``x`` (B, N, s) and force ``f`` (B, N) returns (B, N, q). Where
        the batch mixes members with a well-conditioned modal form and members that need the dense
        fallback, each part is integrated on its own: an integrand whose coefficients differ per member
        takes the keyword ``members`` (the batch indices of the rows of ``x``) and is given it there.
    forcing : Forcing
    name : callable, optional
        ``name(i)``: the model's name for the one-line error at a resonance.
    degree : array_like, shape (s,) or (B, s), optional
        The integrand's polynomial degree in each state (default: 4 in every state), which sizes the
        panels (:func:`panels`): e.g. 4 in the body's states for the squared power products and 2 in a
        filter's states whose output is only squared.

    Returns
    -------
    ndarray, shape (B, q)

    Raises
    ------
    HarmonicError
        At a resonance (:data:`RESONANCE`), naming the mode and its damping.

    Examples
    --------
    One mass on a spring and damper under a rectangular pulse train; the mean of ``F v`` is the
    damper's mean ``c v^2``:

    >>> m, c, k = 1.0, 3.0, 900.0
    >>> A = np.array([[[0.0, 1.0], [-k / m, -c / m]]]); b = np.array([[0.0, 1.0 / m]])
    >>> pulse = Forcing((Piece(0.01, np.array([100.0 + 0j]), np.array([0]), np.array([0j])),
    ...                  Piece(0.04, np.zeros(0, complex), np.zeros(0, int), np.zeros(0, complex))))
    >>> I = periodic_integrals(A, b, lambda x, f: np.stack([f * x[..., 1], c * x[..., 1] ** 2], -1), pulse)
    >>> bool(abs(I[0, 0] / I[0, 1] - 1) < 1e-12)
    True
    """
    A, b = np.asarray(A, dtype=float), np.asarray(b, dtype=float)
    P = forcing.period
    mod = _Modal(A)
    _check_resonance(mod.lam, forcing, name)
    out = [None] * A.shape[0]
    good = np.flatnonzero(mod.well)
    if good.size:
        lam, V, r = mod.lam[good], mod.V[good], (mod.Vi[good] @ b[good][..., None])[..., 0]
        deg = mod.degree(degree)
        nodes = _Nodes(forcing, lam, r, P, None if deg is None else deg[good])
        ustar = nodes.end / -np.expm1(lam * P)                        # (B, s)
        modal = _of_members(integrand, good, A.shape[0])
        total = 0.0
        for lo in range(0, nodes.tau.size, _CHUNK):
            sl = slice(lo, lo + _CHUNK)
            u = nodes.E[:, sl] * ustar[:, None, :] + nodes.q[:, sl]
            x = (u @ np.swapaxes(V, 1, 2)).real
            total = total + _integrate(modal, x, nodes.f[sl], nodes.w[sl], good.size)
        for i, g in enumerate(good):
            out[g] = total[i]
    for g in np.flatnonzero(~mod.well):
        tau, w, xq, E, f, end, Phi = _dense_nodes(A[g], b[g], forcing, P)
        xstar = np.linalg.solve(np.eye(A.shape[-1]) - Phi, end)
        x = xq + np.einsum("nij,j->ni", E, xstar)
        out[g] = _integrate(_of_members(integrand, [g], A.shape[0]), x[None], f, w, 1)[0]
    return np.stack(out)


def _check_resonance(lam, forcing: Forcing, name):
    P = forcing.period
    bad = _resonance(lam, P)
    if bad.size:
        i, j = bad[0]
        lj = complex(lam[i, j])
        k = int(round(abs(lj.imag) * P / (2 * math.pi)))
        raise HarmonicError(Resonance(int(i), lj, k).message(name(int(i)) if name else ""))


@_one_blas_thread
def window_integrals(A, b, integrand, forcing: Forcing, T: float, *, name=None, degree=None):
    """``int_0^T g(x(t), F(t)) dt`` of the response from rest, ``x(0) = 0``, (B, q).

    Arguments as :func:`periodic_integrals`; ``T`` [s] > 0. Exact at and near resonances (the secular
    terms are in the closed forms; nothing is split into a large periodic part and a large transient).
    A window whose transient never decays (an undamped mode) is stepped period by period: refused beyond
    :data:`MAX_NODE_PERIODS` nodes.

    Examples
    --------
    One mass under a sine from rest, the integral of ``z^2`` against time stepping:

    >>> m, c, k_ = 2.0, 3.0, 800.0
    >>> A = np.array([[[0.0, 1.0], [-k_ / m, -c / m]]]); b = np.array([[0.0, 1.0 / m]])
    >>> I = window_integrals(A, b, lambda x, f: x[..., :1] ** 2, Forcing.harmonic(30.0, [1], [5.0]), 1.3)
    >>> from scipy.integrate import solve_ivp
    >>> s = solve_ivp(lambda t, y: [y[1], (5 * np.sin(30 * t) - c * y[1] - k_ * y[0]) / m, y[0] ** 2],
    ...               (0, 1.3), [0, 0, 0], rtol=1e-12, atol=1e-16, method="DOP853")
    >>> bool(abs(I[0, 0] / s.y[2, -1] - 1) < 1e-8)
    True
    """
    A, b = np.asarray(A, dtype=float), np.asarray(b, dtype=float)
    P = forcing.period
    full = int(math.floor(T / P * (1 + 1e-14)))
    rest = T - full * P
    if full > 0 and rest <= 1e-15 * P:
        rest = 0.0
    mod = _Modal(A)
    out = [None] * A.shape[0]
    good = np.flatnonzero(mod.well)
    if good.size:
        deg = mod.degree(degree)
        res = _window_modal(mod.lam[good], mod.V[good], (mod.Vi[good] @ b[good][..., None])[..., 0],
                            _of_members(integrand, good, A.shape[0]), forcing, full, rest, name, good,
                            None if deg is None else deg[good])
        for i, g in enumerate(good):
            out[g] = res[i]
    for g in np.flatnonzero(~mod.well):
        out[g] = _window_dense(A[g], b[g], _of_members(integrand, [g], A.shape[0]), forcing, full, rest)
    return np.stack(out)


def _guard(live, N, lam, name, index):
    """Refuse a window whose live transient would take more than :data:`MAX_NODE_PERIODS` node-periods."""
    if live * N <= MAX_NODE_PERIODS:
        return
    zeta = -lam.real / np.abs(lam)
    i, j = np.unravel_index(np.argmin(zeta), lam.shape)
    lj = complex(lam[i, j])
    who = f"{name(int(index[i]))}: " if name else ""
    raise HarmonicError(f"{who}window: the transient of the mode at {abs(lj) / (2 * math.pi):.6g} Hz (damping "
                        f"ratio {zeta[i, j]:.3g}) lives through {live} periods of {N} quadrature nodes, above the "
                        f"limit of {MAX_NODE_PERIODS:.0e} node-periods; choose a shorter window or add damping")


def _live_periods(lam, ustar, bound, scale, P, full):
    """Periods until every mode's transient ``|e^{lam p P} u*_j| max_i |V_ij|`` is below 1e-17 of the state scale."""
    dev0 = np.abs(ustar) * bound                                      # (B, s), u_0 = 0
    target = _TINY * scale.min(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        need = np.where(dev0 > target, np.log(target / dev0) / (lam.real * P), 0.0)
    need = np.where(np.isfinite(need), need, full)
    return int(min(full, math.ceil(float(need.max())) + 1)) if need.size else 0


def _window_modal(lam, V, r, integrand, forcing, full, rest, name, index, degree=None):
    B, s = lam.shape
    P = forcing.period
    nodes = _Nodes(forcing, lam, r, P, degree)
    c = nodes.end
    eP = np.exp(lam * P)
    periodic = None
    scale = None
    steady = _resonance(lam, P).size == 0
    if steady and full > 0:
        ustar = c / -np.expm1(lam * P)
        per, xmax = 0.0, 0.0
        for lo in range(0, nodes.tau.size, _CHUNK):
            sl = slice(lo, lo + _CHUNK)
            u = nodes.E[:, sl] * ustar[:, None, :] + nodes.q[:, sl]
            x = (u @ np.swapaxes(V, 1, 2)).real
            per = per + _integrate(integrand, x, nodes.f[sl], nodes.w[sl], B)
            xmax = np.maximum(xmax, np.abs(x).max(axis=1))
        periodic = per
        scale = xmax + 1e-300                                        # (B, s)
    u = np.zeros((B, s), dtype=complex)
    bound = np.abs(V).max(axis=1)                                     # (B, s): size of each mode in the states
    live = full if periodic is None else _live_periods(lam, ustar, bound, scale, P, full)
    _guard(live, nodes.tau.size, lam, name, index)
    p = 0
    acc = None
    while p < live:
        block = min(64, live - p)
        us = np.empty((B, block, s), dtype=complex)
        for j in range(block):
            us[:, j] = u
            u = eP * u + c
        part = 0.0
        chunk = max(NODES, 4 * _CHUNK // block)                       # (B, block, chunk, s) stays ~15 MB a model
        for lo in range(0, nodes.tau.size, chunk):
            sl = slice(lo, lo + chunk)
            uu = nodes.E[:, None, sl] * us[:, :, None, :] + nodes.q[:, None, sl]   # (B, block, n, s)
            x = (uu.reshape(B, -1, s) @ np.swapaxes(V, 1, 2)).real
            g = integrand(x, np.broadcast_to(np.tile(nodes.f[sl], block), x.shape[:2]))
            part = part + np.tile(nodes.w[sl], block) @ g
        acc = part if acc is None else acc + part
        p += block
    if p < full:
        rest_periods = full - p
        acc = periodic * rest_periods if acc is None else acc + periodic * rest_periods
        u = ustar.copy()                                              # transient gone
    if rest > 0:
        tail = _Nodes(forcing, lam, r, rest, degree)
        part = 0.0
        for lo in range(0, tail.tau.size, _CHUNK):
            sl = slice(lo, lo + _CHUNK)
            uu = tail.E[:, sl] * u[:, None, :] + tail.q[:, sl]
            x = (uu @ np.swapaxes(V, 1, 2)).real
            part = part + _integrate(integrand, x, tail.f[sl], tail.w[sl], B)
        acc = part if acc is None else acc + part
    return acc


def _window_dense(A, b, integrand, forcing, full, rest):
    P = forcing.period
    s = A.shape[0]
    tau, w, xq, E, f, c, Phi = _dense_nodes(A, b, forcing, P)
    x = np.zeros(s)
    acc = 0.0
    for _ in range(full):                                            # the fallback steps every period
        xx = xq + E @ x
        acc = acc + _integrate(integrand, xx[None], f, w, 1)[0]
        x = Phi @ x + c
    if rest > 0:
        tau, w, xq, E, f, _, _ = _dense_nodes(A, b, forcing, rest)
        acc = acc + _integrate(integrand, (xq + E @ x)[None], f, w, 1)[0]
    return acc
