"""RMS powers over a window [0, T] of the response from rest, in closed form.

This is the paper's protocol (section 4; :doc:`/guide/window`): the equations of
motion are started from rest, ``z(0) = z'(0) = 0``, and the RMS of each power
product is taken over ``[0, T]`` (T = 300 s in the paper).

Derivation
----------
The response from rest is the periodic response plus a free transient,

    z(t) = Im(Z e^{iwt}) + z_tr(t),   x_tr(t) = V e^{Lt} V^{-1} x_tr(0),

with the state ``x = [z; z']``, ``A = [[0, I], [-M^{-1}K, -M^{-1}C]] = V L V^{-1}``
(eigenvalues ``l_1..l_2n``) and ``x_tr(0) = -[Im Z; w Re Z]`` so that the sum
starts from rest. With ``u = V^{-1} x_tr(0)`` each coordinate is a finite sum of
exponentials,

    z_j^(p)(t) = a_p e^{iwt} + conj(a_p) e^{-iwt} + sum_k R_p[j, k] u_k e^{l_k t},
    a_p = (iw)^p Z_j / 2i,   R_p[j, k] = V[j, k] l_k^p          (p-th derivative),

and a power product ``p(t) = alpha z_j^(p) z_j^(q)`` ((p, q) = (2, 1) inertia with
alpha = m_j, (1, 1) loss with C_jj, (0, 1) elasticity with K_jj; eq. 4.2-4.7) is

    p = P0 + P1 + P2,
    P0 = A_2 e^{2iwt} + A_0 + conj(A_2) e^{-2iwt}                     (steady x steady)
    P1 = sum_k B+_k e^{(iw + l_k) t} + B-_k e^{(-iw + l_k) t}          (steady x transient)
    P2 = sum_{k <= l} D_kl e^{(l_k + l_l) t},  D_kl = Rsym_kl u_k u_l   (transient x transient)

Its mean square over the window is exact,

    mean_{[0,T]} p^2 = sum over pairs of terms  c c' phi((s + s') T),
    phi(x) = (e^x - 1) / x,  phi(0) = 1,

(``s``, ``s'`` the exponents of the two terms). Sorted by what they depend on:

- ``P2^2``: ``sum_{P,Q} D_P D_Q phi((sigma_P + sigma_Q) T)`` with ``sigma_P = l_k + l_l``.
  The kernel depends on the model and T only: it is computed once per model
  (:func:`prepare_window`), turned into a real symmetric matrix ``M`` by pairing
  each pair P with its complex conjugate (the signal is real, so ``D`` has
  conjugate symmetry; the coordinates are ``Re D_P``, ``Im D_P``), and the
  frequency-dependent part is one real matrix product ``xi M xi^T`` batched over
  frequencies and points: the cost is ``3n P^2`` per frequency with
  ``P = n (2n + 1)``. M is the Gram matrix of real exponentials on [0, T] (positive
  semidefinite) and numerically of low rank (Cauchy-like, ``-1/((sigma_P + sigma_Q) T)``
  once decayed): a pivoted Cholesky factor ``M ~ L L^T`` of r columns built from r of
  its rows (:func:`_low_rank`; r = 158 of P = 3240 on a 40-point chain) makes it
  ``|xi L|^2``, ``3n P r`` per frequency, and the guard below adds its truncation bound.
  Models whose factor would exceed P/4 columns (lightly damped) keep the dense M.
- ``P1 P2``: ``4 Re sum_{k,P} B+_k D_P phi((iw + l_k + sigma_P) T)``, a batched
  product ``D E^T`` with the per-frequency kernel ``E`` (2n x P), evaluated as
  ``(e^{iwT} e^{(l_k + sigma_P) T} - 1) / ((iw + l_k + sigma_P) T)`` from the
  model's ``e^{(l_k + sigma_P) T}`` (no transcendental function per element; where
  the numerator falls below 1/2 the accurate :func:`phi` is used instead; where it
  has decayed to 0, ``-1/x`` in real arithmetic, :func:`_pair_kernel_sums`): ``6n^4``
  per frequency, the largest cost of the large models;
- ``P0 P2``, ``P1^2``: sums over the pairs with the kernels ``phi(sigma_P T)`` (model
  only) and ``phi((2iw + sigma_P) T)``;
- ``P0^2``, ``P0 P1``: a few terms per point.

For models up to 12 points (:data:`COMPACT_POINTS`, :func:`_is_compact`) the two largest sums are
folded further: ``u_k W_P = u_k u_l u_m`` and ``W_P W_Q`` depend only on the multiset
of eigenvalue indices, and so do their kernels, so the sums run over the distinct
triples and quadruples (``C(2n+2, 3)`` and ``C(2n+3, 4)``) with model tensors that
absorb the row coefficients (:class:`_Prep`); beyond that the pair form above keeps
the model's arrays at ``O(n^4)`` bytes. Every sum over modes is then a matrix
product of a per-frequency vector with a model tensor.

With the eigenvalues in exact conjugate pairs (every underdamped mode), the quadruple of
the partners carries the conjugate term, so ``P2^2`` sums one of each pair twice
(:func:`_conjugate_half`: about half the quadruples). Where ``e^{mu T}`` has decayed
to 0 (all of them at T = 300 s on the paper models), ``phi((iqw + mu) T) = -1/((iqw + mu) T)``
exactly (:func:`_kernel`).

(The symmetric terms with ``-iw`` are the complex conjugates of those with ``+iw``:
hence the ``2 Re`` and ``4 Re``.) The mean of p is ``A_0 + 2 Re(A_2 phi(2iwT)) +
sum_k (B+_k phi((iw + l_k)T) + B-_k phi((-iw + l_k)T)) + sum_P D_P phi(sigma_P T)``.
``phi`` is evaluated through ``expm1`` with the real and imaginary parts split (no
cancellation near 0) and tends to ``-1/x`` for large negative real parts, so T may
range from a few periods to 10^6 s and beyond with full accuracy.

Points with no path to the force
--------------------------------
The points are split into the connected components of the graph of the non-zero
off-diagonal entries of C and K. A component on which no force acts stays at
rest: its response and powers are exactly 0 and nothing is computed for it. Each
forced component is decomposed on its own (its eigenvalues do not mix with those
of the others).

Accuracy guard and exact fallback
---------------------------------
The rounding error of the sum is below ``eps * sum |c| |c'| |phi|``, which by
Cauchy-Schwarz (``|phi((s + s') T)| <= nu(s) nu(s')``, ``nu(s)^2 = phi(2 Re(s) T)``,
the Gram matrix of the exponentials on [0, T]) is below ``eps * S^2`` with
``S = sum |c| nu(s)``: O(P) per point. Where ``eps S^2`` exceeds :data:`TOLERANCE`
times the result (or, for powers below :data:`FLOOR` times the largest of their
kind, times that floor) — nearly repeated eigenvalues, where the modal coefficients
grow like 1/separation and cancel — the element is recomputed exactly: by
:func:`quadrature_window` where that takes at most :data:`QUADRATURE_PANELS`
panels, else by :func:`lyapunov_window`, which needs no eigenvectors: the same integrals follow from
Sylvester and Lyapunov equations for ``x``, ``x x^T`` and the pair products
``x_k x_l`` (Bartels-Stewart, backward stable), in time and memory bounded by the
model size (``O(n^6)`` and ``O(n^4)``), whatever T and w.

Memory
------
Models are prepared and frequencies evaluated in chunks sized so that the working
arrays stay below :data:`MEMORY_BUDGET` bytes (the point rows are split too when a
single frequency would not fit), and so that the largest per-frequency array of a chunk
is about :data:`CHUNK_BYTES` (it stays in the cache); the chunks write their large
arrays into buffers reused from one chunk to the next (:class:`_Workspace`).
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np

from .blas import blas_threads
from .products import KINDS
from .steady import displacement

__all__ = ["phi", "exponential_sums", "window_powers", "prepare_window", "WindowModel", "components",
           "lyapunov_window", "quadrature_window", "TOLERANCE", "MEMORY_BUDGET"]

#: Largest accepted rounding-error bound (relative) of the exponential-sum result. The bound
#: (Cauchy-Schwarz, module docstring) is a worst case: measured 50 to 1000 times the actual error
#: (a nearly critically damped oscillator: bound 5e-10, error 8e-12; a 20-point chain: 1e-10, 1e-13).
#: 1e-11, as before the per-model rewrite: with :data:`FLOOR` it costs nothing measurable on the
#: chains (20 x 200 and 40 x 200 frequencies took the same time as with 3e-10) and keeps windows
#: shorter than one period exact (at 3e-10, T = 0.02 s at 16 Hz lost 3e-11 relative).
TOLERANCE = 1e-11

#: Powers below FLOOR times the largest of their kind (same model and frequency) are held to
#: TOLERANCE times that floor in absolute terms rather than relative (far points of long chains
#: at high frequency, 1e-30 of the drive point's power, need no 10 significant digits).
FLOOR = 1e-6

#: BLAS threads used by the contractions (None: the library's setting), see :func:`harmonic.engine.blas.blas_threads`.
BLAS_THREADS = 1

#: Bytes of working memory the window measure may use at once (prepared models and chunks).
MEMORY_BUDGET = 10**9

_EPS = np.finfo(float).eps
#: product -> (which diagonal, derivative orders of the two factors)
_ORDERS = {"inertia": ("m", 2, 1), "loss": ("C", 1, 1), "elasticity": ("K", 0, 1)}
#: relative size below which normalised modal amplitudes and model tensors are set to 0 (no subnormals)
_FLUSH = 1e-150
#: largest (-Re l) T beyond which the transient at T is below e^-100 and set to 0
_DECAYED = 100.0


def phi(x):
    """``(e^x - 1)/x`` for complex x, accurate near 0; ``phi(0) = 1``.

    Examples
    --------
    >>> x = np.array([2e-9j, -1e4 + 0j])
    >>> bool(np.allclose(phi(x), [1 + x[0] / 2, -1 / x[1]], rtol=1e-15, atol=0))   # 1 + x/2 near 0, -1/x far
    True
    >>> float(phi(np.array(0j)).real)
    1.0
    """
    x = np.asarray(x, dtype=complex)
    re, im = x.real, x.imag
    em1 = np.expm1(re) * np.cos(im) - 2.0 * np.sin(0.5 * im) ** 2 + 1j * np.exp(re) * np.sin(im)
    zero = x == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        out = em1 / np.where(zero, 1.0, x)
    return np.where(zero, 1.0 + 0j, out)


def _phi_shifted(e_shift, e_mu, x):
    """``phi(x)`` with ``e^x = e_shift * e_mu`` given (``x = (iqw + mu) T``); shapes broadcast.

    One complex product per element; where ``|e^x - 1| < 1/2`` (the product's
    rounding would not be small relative to the numerator) :func:`phi` is used.
    """
    num = e_shift * e_mu - 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        out = num / x
    bad = np.abs(num) < 0.5
    if bad.any():
        out[bad] = phi(np.broadcast_to(x, out.shape)[bad])
    return out


def _live(e_mu) -> np.ndarray | None:
    """Columns (last axis) where ``e_mu`` is non-zero for some model, or None when that is most of them.

    Elsewhere ``e^{mu T}`` is flushed to 0 (decayed) and :func:`_phi_shifted` reduces to ``-1/x``.
    """
    cols = np.flatnonzero(np.any(e_mu.reshape(-1, e_mu.shape[-1]) != 0, axis=0))
    return None if 2 * cols.size > e_mu.shape[-1] else cols


def _kernel(e_shift, e_mu, x, live):
    """:func:`_phi_shifted` when only the columns ``live`` (:func:`_live`) of ``e_mu`` are non-zero.

    The other columns are ``(e_shift * 0 - 1) / x = -1/x``, the same numbers without the
    products and the cancellation test; ``live`` None: every column as :func:`_phi_shifted`.
    """
    if live is None:
        return _phi_shifted(e_shift, e_mu, x)
    out = np.divide(-1.0, x)
    if live.size:
        out[..., live] = _phi_shifted(e_shift, e_mu[..., live], x[..., live])
    return out


def components(pattern) -> list[np.ndarray]:
    """Connected components of the points: the graph of the non-zero off-diagonal entries.

    Parameters
    ----------
    pattern : array_like of bool, shape (n, n)
        ``pattern[i, j]``: points i and j are joined (an element with k or c non-zero).

    Returns
    -------
    list of ndarray of int
        The points of each component, ascending, components ordered by their first point.

    Examples
    --------
    >>> p = np.zeros((4, 4), bool); p[0, 2] = p[2, 0] = True
    >>> [c.tolist() for c in components(p)]
    [[0, 2], [1], [3]]
    """
    pattern = np.asarray(pattern, dtype=bool)
    n = pattern.shape[0]
    label = np.full(n, -1)
    out = []
    for start in range(n):
        if label[start] >= 0:
            continue
        label[start] = len(out)
        stack, members = [start], [start]
        while stack:
            i = stack.pop()
            for j in np.flatnonzero(pattern[i] | pattern[:, i]):
                if label[j] < 0:
                    label[j] = len(out)
                    stack.append(j)
                    members.append(j)
        out.append(np.array(sorted(members), dtype=np.intp))
    return out


def exponential_sums(m, C, K, omega, force):
    """The response from rest as sums of exponentials.

    Parameters
    ----------
    m : ndarray, shape (B, n)
    C, K : ndarray, shape (B, n, n)
    omega : ndarray, shape (B,)
    force : ndarray, shape (B, n)

    Returns
    -------
    s : ndarray, shape (B, N), complex
        Exponents ``(iw, -iw, l_1..l_2n)``, N = 2n + 2 [1/s].
    a : ndarray, shape (B, n, N), complex
        Coefficients: ``z_j(t) = sum_k a[j, k] exp(s_k t)`` [m].
    Z : ndarray, shape (B, n), complex
        Steady-state amplitudes [m].
    """
    B, n = m.shape
    Z = displacement(m, C, K, omega, force)
    minv = 1.0 / m
    A = np.zeros((B, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -minv[:, :, None] * K
    A[:, n:, n:] = -minv[:, :, None] * C
    lam, V = np.linalg.eig(A)
    x0 = -np.concatenate([Z.imag, omega[:, None] * Z.real], axis=1).astype(complex)
    w = np.linalg.solve(V, x0[..., None])[..., 0]
    s = np.concatenate([1j * omega[:, None], -1j * omega[:, None], lam], axis=1)
    zs = Z / 2j
    a = np.concatenate([zs[:, :, None], np.conj(zs)[:, :, None], V[:, :n, :] * w[:, None, :]], axis=2)
    return s, a, Z




def _state_matrix(m, C, K):
    """``A = [[0, I], [-M^-1 K, -M^-1 C]]``: (..., 2n, 2n) from m (..., n), C, K (..., n, n)."""
    n = m.shape[-1]
    A = np.zeros(m.shape[:-1] + (2 * n, 2 * n))
    A[..., :n, n:] = np.eye(n)
    A[..., n:, :n] = -K / m[..., :, None]
    A[..., n:, n:] = -C / m[..., :, None]
    return A


def _rows(n):
    """Row layout of the products: (derivative order p, point j) for the 3n rows (inertia, loss, elasticity)."""
    p = np.repeat([_ORDERS[k][1] for k in KINDS], n)
    return p, np.tile(np.arange(n), len(KINDS))


@functools.lru_cache(maxsize=16)
def _multisets(N: int, size: int) -> np.ndarray:
    """The sorted multisets of ``size`` indices out of N: (size, count) int (lexicographic)."""
    return np.array(list(itertools.combinations_with_replacement(range(N), size)), dtype=np.intp).T.reshape(size, -1)


@functools.lru_cache(maxsize=16)
def _split_table(N: int, size: int, first: int):
    """:func:`_splits` of the multisets of ``size`` out of N (model independent, computed once per N)."""
    I, J = np.triu_indices(N)
    pidx = np.zeros((N, N), dtype=np.intp)
    pidx[I, J] = pidx[J, I] = np.arange(I.size)
    return tuple(_splits(_multisets(N, size), first, pidx))


def _partners(lam: np.ndarray) -> np.ndarray:
    """Index of each eigenvalue's conjugate in LAPACK's order for real matrices (B, N): the next one
    after a positive imaginary part, the previous one after a negative, itself when real."""
    k = np.arange(lam.shape[1])
    return np.clip(np.where(lam.imag > 0, k + 1, np.where(lam.imag < 0, k - 1, k)), 0, lam.shape[1] - 1)


def _conjugate_half(lam: np.ndarray, quad: np.ndarray):
    """The quadruples to keep when the conjugate quadruple's term is the conjugate: (kept (Nk,), weights (Nk,)).

    With the eigenvalues in exact conjugate pairs, alike in every model of the batch
    (LAPACK's order for real matrices: ``l_k, conj(l_k)`` adjacent), the term of the
    quadruple of the partners is the complex conjugate of the term itself (the signal is
    real: ``u`` and ``Rsym`` of the partners are the conjugates), so ``Re(U4 . H)`` sums
    each pair of partner quadruples as twice the first (weight 2; self-conjugate ones: 1).
    None when the pairing does not hold (then every quadruple is kept).
    """
    N = lam.shape[1]
    partner = _partners(lam)
    if not (np.all(partner == partner[:1]) and np.all(np.take_along_axis(lam, partner, axis=1) == np.conj(lam))):
        return None
    conj = np.sort(partner[0][quad], axis=0)

    def rank(a):                                       # the multisets are sorted lexicographically: keys ascend
        return ((a[0] * N + a[1]) * N + a[2]) * N + a[3]

    own = np.arange(quad.shape[1])
    other = np.searchsorted(rank(quad), rank(conj))
    kept = np.flatnonzero(own <= other)
    return kept, np.where(other[kept] == kept, 1.0, 2.0)


def _splits(sets: np.ndarray, first: int, pidx: np.ndarray):
    """Distinct ordered splits of each multiset into its first ``first`` (a pair or one index) and the rest.

    ``sets`` (s, count) sorted. Returns a list of (head, pair index of the rest, valid mask),
    one per choice of positions for the head, duplicates (equal multisets) masked.
    """
    s = sets.shape[0]
    out, seen = [], []
    for head in itertools.combinations(range(s), first):
        rest = [i for i in range(s) if i not in head]
        h = sets[list(head)]
        key = np.concatenate([h, sets[rest]], axis=0)
        valid = np.ones(sets.shape[1], dtype=bool)
        for other in seen:
            valid &= ~np.all(other == key, axis=0)
        seen.append(key)
        hid = h[0] if first == 1 else pidx[h[0], h[1]]
        out.append((hid, pidx[sets[rest[0]], sets[rest[1]]], valid))
    return out


def _compact_bytes(n: int) -> int:
    """Bytes of the triple and quadruple tensors of one model (the compact contraction)."""
    N, R = 2 * n, 3 * n
    nt, nq = math.comb(N + 2, 3), math.comb(N + 3, 4)
    return 16 * R * (nq + 2 * nt) + 48 * (nq + nt)


@dataclass(frozen=True, eq=False)
class _Prep:
    """The model-only part of the window measure for a batch of B models of n points (one component).

    Arrays have the model batch as leading axis; ``P = n (2n + 1)`` pairs ``(I[P], J[P])``
    of the N = 2n eigenvalues, ``R = 3n`` product rows (:func:`_rows`). Transposed
    tensors (``...T``, (B, ., R)) carry the row weights alpha (alpha^2 for products of two).
    ``compact``: the P1 P2 and P2^2 sums are folded onto the distinct triples and
    quadruples of eigenvalues (their products of modal amplitudes and their kernels
    depend on the multiset only), else done with the pair kernel ``M`` (or its low-rank
    factor ``L``) and ``E[k, P]``.
    """

    T: np.ndarray          # (B,) window [s]
    lam: np.ndarray        # (B, N) eigenvalues [1/s]
    VinvT: np.ndarray      # (B, N, N) inverse eigenvector matrix, transposed
    alpha: np.ndarray      # (B, R) m_j, C_jj, K_jj per row
    RqpT1: np.ndarray      # (B, N, 2R) alpha V[j, k] l_k^q | alpha V[j, k] l_k^p
    pairT: np.ndarray      # (B, P, 4R) Rsym = alpha S[Rp, Rq] (D_P = Rsym_P W_P) | alpha^2 S[Rq, Rq] | S[Rp, Rq] | S[Rp, Rp]
    pairT0: np.ndarray     # (B, P, 4R) phi(sigma_P T) pairT (the kernel of P0 P2 and P1^2 folded in)
    absT: np.ndarray       # (B, N + P, 3R) block diagonal (|alpha Rq| | |alpha Rp|) and |Rsym|, for the guard
    eL: np.ndarray         # (B, N) e^{l_k T}
    sig: np.ndarray        # (B, P) pair sums
    eS: np.ndarray         # (B, P) e^{sigma_P T}
    phi0: np.ndarray       # (B, P) phi(sigma_P T)
    nu1: np.ndarray        # (B, N) sqrt(phi(2 Re l_k T))
    nuP: np.ndarray        # (B, P) sqrt(phi(2 Re sigma_P T))
    bad: np.ndarray        # (B,) eigen-decomposition unusable (singular eigenvector matrix)
    I: np.ndarray
    J: np.ndarray
    compact: bool
    # compact: triples t and quadruples q
    tri: np.ndarray = None      # (3, Nt)
    muT3: np.ndarray = None     # (B, Nt) (l_a + l_b + l_c) T
    e3: np.ndarray = None       # (B, Nt) or (B, N, P) e^{mu T}
    TqpT: np.ndarray = None     # (B, Nt, 2R) alpha sum Rq[k] Rsym[P] over (k, P) -> t | with Rp
    quad: np.ndarray = None     # (4, Nq)
    HT: np.ndarray = None       # (B, 2 Nk, R) H = phi_q sum Rsym_P Rsym_Q over (P, Q) -> q: rows Re H_q, -Im H_q
    q0: np.ndarray = None       # (Nk,) pair of the first two indices of each kept quadruple (_conjugate_half)
    q2: np.ndarray = None       # (Nk,) pair of the last two
    # large: pair kernel
    mu3T: np.ndarray = None     # (B, N, P) (l_k + sigma_P) T
    a3: np.ndarray = None       # (B, N, P) Re(mu3T), contiguous
    b3: np.ndarray = None       # (B, N, P) Im(mu3T), contiguous
    a2: np.ndarray = None       # (B, N, P) Re(mu3T)^2
    live3: np.ndarray = None    # (L,) the pairs P with e3 non-zero for some k (:func:`_live`; all when most are)
    M: np.ndarray = None        # (B, P, P) real symmetric P2^2 kernel in the real coordinates (or None: L)
    L: np.ndarray = None        # (B, P, r) its low-rank factor, M ~ L L^T (:func:`_low_rank`), or None: M
    absGE: np.ndarray = None    # (B, P, 2R) (|G1| | |G2|) sqrt(E_ii), E = M - L L^T, transposed: L's truncation
    cidx: np.ndarray = None     # (B, P)
    G1: np.ndarray = None       # (B, R, P) xi = G1 Re W_c + G2 Im W_c
    G2: np.ndarray = None

    @property
    def n(self) -> int:
        return self.lam.shape[1] // 2


class _PairKernel:
    """Entries of the real symmetric ``P2^2`` kernel ``M`` of B models (the pair-kernel contraction).

    Pair P stands for the real coordinate ``Re D_c`` or ``Im D_c`` of its representative
    ``c`` (of P and its conjugate partner), ``D_P = u1_P D_c + conj(u1_P) conj(D_c)``, so

        M[i, i'] = 2 Re(u_i u_i' Phi[c_i, c_i'] + u_i conj(u_i') Phi[c_i, conj(c_i')]),
        Phi[a, b] = phi((sigma_a + sigma_b) T),

    ``xi M xi^T = (1/T) int_0^T P2(t)^2 dt`` for the real coordinates ``xi`` of any real
    transient product: M is the Gram matrix of real functions on [0, T], positive semidefinite.
    ``sc`` (B, P) the sigma of the representatives, ``esc`` their ``e^{sigma T}``, ``u1``
    (B, P), ``Tb`` (B, 1).
    """

    def __init__(self, sc, esc, u1, Tb):
        self.sc, self.esc, self.u1, self.Tb = sc, esc, u1, Tb

    def _entries(self, sa, ea, ua, sb, eb, ub, T):
        term = ua * (ub * _phi_shifted(ea, eb, (sa + sb) * T)
                     + np.conj(ub) * _phi_shifted(ea, np.conj(eb), (sa + np.conj(sb)) * T))
        return 2.0 * term.real

    def rows(self, lo: int, hi: int) -> np.ndarray:
        """``M[:, lo:hi, :]`` (B, hi - lo, P)."""
        blk = slice(lo, hi)
        return self._entries(self.sc[:, blk, None], self.esc[:, blk, None], self.u1[:, blk, None],
                             self.sc[:, None, :], self.esc[:, None, :], self.u1[:, None, :], self.Tb[:, :, None])

    def row(self, i: np.ndarray) -> np.ndarray:
        """``M[b, i[b], :]`` of each model b (B, P)."""
        b = np.arange(i.size)
        return self._entries(self.sc[b, i][:, None], self.esc[b, i][:, None], self.u1[b, i][:, None],
                             self.sc, self.esc, self.u1, self.Tb)

    def diagonal(self) -> np.ndarray:
        """``M[b, i, i]`` (B, P)."""
        return self._entries(self.sc, self.esc, self.u1, self.sc, self.esc, self.u1, self.Tb)


def _pair_coordinates(lam, sig, Tb, I, J, pidx):
    """The real coordinates of the pairs and their kernel: (:class:`_PairKernel`, cidx (B, P), imag (B, P)).

    Pair P and its conjugate partner share the representative ``cidx[P]`` (the smaller
    index); P carries ``Re D_c`` (``imag`` False) or ``Im D_c``. ``lam`` (B, N), ``sig``
    (B, P) the pair sums, ``Tb`` (B, 1), ``I, J, pidx`` the pair indexing.
    """
    partner = _partners(lam)
    ok = np.take_along_axis(lam, partner, axis=1) == np.conj(lam)
    if not ok.all():                                   # pragma: no cover - not seen with LAPACK's ordering
        near = np.argmin(np.abs(lam[:, None, :] - np.conj(lam)[:, :, None]), axis=2)
        partner = np.where(ok, partner, near)
    pbar = pidx[partner[:, I], partner[:, J]]                           # (B, P)
    own = np.arange(I.size)[None, :]
    cidx = np.minimum(own, pbar)
    u1 = np.where(own < pbar, 1.0 + 0j, np.where(own == pbar, 0.5 + 0j, 1j))
    sc = np.take_along_axis(sig, cidx, axis=1)                           # sigma of c_i
    return _PairKernel(sc, _flush(np.exp(sc * Tb), 0.0), u1, Tb), cidx, own > pbar


def _dense_kernel(kern: _PairKernel, budget: int) -> np.ndarray:
    """The whole kernel M (B, P, P), in row blocks of about budget / 4 bytes of temporaries."""
    B, Pn = kern.sc.shape
    M = np.empty((B, Pn, Pn))
    rows = max(1, int(budget // 4 // max(1, 48 * Pn * B)))
    for lo in range(0, Pn, rows):
        M[:, lo:lo + rows] = kern.rows(lo, min(lo + rows, Pn))
    return M


#: Truncation of the low-rank factor of the P2^2 kernel (:func:`_low_rank`): every residual diagonal entry
#: at most LOW_RANK times the kernel's own, so the quadratic form's truncation error is at most
#: ``LOW_RANK (sum_i |xi_i| sqrt(M_ii))^2`` (a few times eps; the accuracy guard adds the bound).
#: 0: no factor, the dense kernel (as for models whose factor would exceed a quarter of the pairs).
LOW_RANK = 1e-15


def _low_rank(kern: _PairKernel, *, cap: int):
    """A factor L (B, P, r) with ``M ~ L L^T`` and the residual diagonal E_ii (B, P): pivoted Cholesky of M.

    M is positive semidefinite (:class:`_PairKernel`). Each step takes the pair whose
    residual diagonal ``E_ii`` (of ``E = M - L L^T``, itself positive semidefinite) is
    largest relative to ``M_ii`` and removes its row; it stops when ``E_ii <= LOW_RANK M_ii``
    for every pair of every model. Then ``|E_ij| <= sqrt(E_ii E_jj)`` gives, for any
    coordinates xi, ``|xi E xi^T| <= (sum_i |xi_i| sqrt(E_ii))^2 <= LOW_RANK (sum_i |xi_i|
    sqrt(M_ii))^2``: the accuracy guard adds the first bound (with ``|xi_i| <= |G1| |Re W| +
    |G2| |Im W|``), the rounding of E_ii being that of M's own entries (its ``eps S^2``).
    The kernel of separated exponents is numerically of low rank (Cauchy-like:
    ``-1/((sigma + sigma') T)`` once decayed): on the chains of 14, 20, 30 and 40 points
    (T = 300 s) r = 80, 102, 138 and 158 of P = 406, 820, 1830 and 3240. Costs r rows of M and
    ``O(P r^2)``; returns (None, None) (use the dense M) when r would exceed ``cap``.
    The models of a batch share r (a converged model's further columns are 0).
    """
    B, Pn = kern.sc.shape
    diag = kern.diagonal()
    scale = np.where(diag > 0, diag, np.inf)
    resid = np.maximum(diag, 0.0)
    L = np.zeros((B, Pn, min(cap, Pn) + 1))
    b = np.arange(B)
    for k in range(L.shape[2]):
        rel = resid / scale
        i = np.argmax(rel, axis=1)
        top = rel[b, i]
        active = top > LOW_RANK
        if not active.any():
            return np.ascontiguousarray(L[:, :, :k]), resid
        if k == L.shape[2] - 1:
            return None, None
        row = kern.row(i) - np.einsum("bpk,bk->bp", L[:, :, :k], L[b, i, :k])
        col = np.where(active[:, None], row / np.sqrt(np.where(active, resid[b, i], 1.0))[:, None], 0.0)
        L[:, :, k] = col
        resid = np.maximum(resid - col * col, 0.0)
        resid[b[active], i[active]] = 0.0
    return None, None  # pragma: no cover - the loop returns


def _prep_bytes(n: int, compact: bool) -> int:
    """Bytes of one prepared model of n points (arrays kept plus the largest temporaries)."""
    N, P, R = 2 * n, n * (2 * n + 1), 3 * n
    base = 16 * (10 * P * R + 4 * N * R + 8 * P) + 16 * N * N * 4
    if compact:
        return base + 2 * _compact_bytes(n)
    return base + 8 * P * P + 16 * (3 * N * P + 2 * R * P)


#: Largest component (points) contracted over the triples and quadruples; beyond it the pair kernel with
#: its low-rank factor is faster (chains x 2000 frequencies, CPU time: 0.8 s against 1.1 s at n = 12,
#: 1.8 s against 1.3 s at n = 14; at 200 frequencies the pair kernel wins from n = 10: its preparation is cheaper).
COMPACT_POINTS = 12


def _is_compact(n: int, budget: int) -> bool:
    return n <= COMPACT_POINTS and _compact_bytes(n) <= budget // 8


def _flush(a, rel: float = 1e-200):
    """``a`` with entries below ``rel`` times its largest (per model, axis 0) set to 0; rel = 0: below 1e-290."""
    a = np.array(a)
    mag = np.abs(a)
    if rel:
        top = mag.reshape(mag.shape[0], -1).max(axis=1).reshape((-1,) + (1,) * (a.ndim - 1))
        a[mag < rel * top] = 0.0
    else:
        a[mag < 1e-290] = 0.0
    return a


def _pairsum(x, y, I, J, half):
    """``S[x, y]_P = (x_k y_l + x_l y_k) / (2 if k == l)``: sum_kl x_k y_l K_kl = sum_P S_P K_P (K symmetric)."""
    return half * (x[..., I] * y[..., J] + x[..., J] * y[..., I])


def _T(a):
    return np.ascontiguousarray(np.swapaxes(a, 1, 2))


def _eig(m, C, K):
    """Eigenvalues (B, N) and eigenvectors (B, N, N) of the state matrices, complex."""
    lam, V = np.linalg.eig(_state_matrix(m, C, K))
    return lam.astype(complex), V.astype(complex)      # real when all eigenvalues are (overdamped models)


def _prepare_groups(m, C, K, T, *, budget: int = MEMORY_BUDGET) -> list:
    """``[(models, _Prep)]`` of B models, grouped by the conjugate pairing of their eigenvalues.

    Each group is halved by :func:`_conjugate_half` as each of its models alone would be, so
    a batch gives every model the numbers of its own call (a Monte Carlo sample whose mode
    turned overdamped does not stop the halving of the others).
    """
    lam, V = _eig(m, C, K)
    partner = _partners(lam)
    if np.all(partner == partner[:1]):
        return [(np.arange(m.shape[0]), _prepare(m, C, K, T, budget=budget, eig=(lam, V)))]
    keys, inverse = np.unique(partner, axis=0, return_inverse=True)
    groups = [np.flatnonzero(inverse.ravel() == g) for g in range(len(keys))]
    return [(g, _prepare(m[g], C[g], K[g], T[g], budget=budget, eig=(lam[g], V[g]))) for g in groups]


def _prepare(m, C, K, T, *, budget: int = MEMORY_BUDGET, eig=None) -> _Prep:
    """:class:`_Prep` of B models: m (B, n), C, K (B, n, n), T (B,); ``eig``: :func:`_eig`'s result if known."""
    B, n = m.shape
    N = 2 * n
    lam, V = _eig(m, C, K) if eig is None else eig
    bad = np.zeros(B, dtype=bool)
    Vinv = np.zeros_like(V)
    try:
        Vinv[:] = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        for b in range(B):
            try:
                Vinv[b] = np.linalg.inv(V[b])
            except np.linalg.LinAlgError:
                bad[b] = True
    bad |= ~np.all(np.isfinite(Vinv), axis=(1, 2))
    Tb = np.asarray(T, dtype=float).reshape(B)[:, None]
    p, j = _rows(n)
    q = _ORDERS[KINDS[0]][2]
    alpha = np.concatenate([m, np.diagonal(C, axis1=1, axis2=2), np.diagonal(K, axis1=1, axis2=2)], axis=1)
    Vz = V[:, j, :]                                                     # (B, R, N)
    Rp = Vz * lam[:, None, :] ** p[None, :, None]
    Rq = Vz * lam[:, None, :] ** q
    I, J = np.triu_indices(N)
    half = np.where(I == J, 0.5, 1.0)
    al = alpha[:, :, None]
    Spq = _pairsum(Rp, Rq, I, J, half)
    Rsym = al * Spq
    sig = lam[:, I] + lam[:, J]
    pidx = np.zeros((N, N), dtype=np.intp)
    pidx[I, J] = pidx[J, I] = np.arange(I.size)
    phi0 = phi(sig * Tb)
    R = 3 * n
    absT = np.zeros((B, N + I.size, 3 * R))
    absT[:, :N, :R], absT[:, :N, R:2 * R], absT[:, N:, 2 * R:] = np.abs(_T(al * Rq)), np.abs(_T(al * Rp)), np.abs(_T(Rsym))
    Rp, Rq, Rsym, Spq = (_flush(x) for x in (Rp, Rq, Rsym, Spq))
    pairT = _T(np.concatenate([Rsym, al**2 * _pairsum(Rq, Rq, I, J, half), al**2 * Spq,
                               al**2 * _pairsum(Rp, Rp, I, J, half)], axis=1))
    common = dict(T=Tb[:, 0], lam=lam, VinvT=_T(Vinv), alpha=alpha, RqpT1=_T(np.concatenate([al * Rq, al * Rp], 1)),
                  pairT=pairT, pairT0=phi0[:, :, None] * pairT, absT=absT,
                  eL=_flush(np.exp(lam * Tb), 0.0), sig=sig, eS=_flush(np.exp(sig * Tb), 0.0), phi0=phi0,
                  nu1=np.sqrt(phi(2.0 * lam.real * Tb).real), nuP=np.sqrt(phi(2.0 * sig.real * Tb).real),
                  bad=bad, I=I, J=J)
    if _is_compact(n, budget):
        tri, quad = _multisets(N, 3), _multisets(N, 4)
        mu3 = lam[:, tri].sum(axis=1)                                    # (B, Nt)
        Tq = np.zeros((B, 3 * n, tri.shape[1]), dtype=complex)
        Tp = np.zeros_like(Tq)
        for k, P, valid in _split_table(N, 3, 1):                        # (k, P) -> t
            Tq += valid * (al * Rq[:, :, k]) * Rsym[:, :, P]
            Tp += valid * (al * Rp[:, :, k]) * Rsym[:, :, P]
        H = np.zeros((B, 3 * n, quad.shape[1]), dtype=complex)
        for P, Q, valid in _split_table(N, 4, 2):                        # (P, Q) -> q
            H += valid * Rsym[:, :, P] * Rsym[:, :, Q]
        H *= phi(lam[:, quad].sum(axis=1) * Tb)[:, None, :]
        Tq, Tp, H = _flush(Tq), _flush(Tp), _flush(H)
        q0, q2 = _pairs_of_cached(N, 0), _pairs_of_cached(N, 2)
        half = _conjugate_half(lam, quad)
        if half is not None:
            kept, weight = half
            H, q0, q2 = H[:, :, kept] * weight, q0[kept], q2[kept]
        HT = np.empty((B, 2 * H.shape[2], 3 * n))
        HT[:, 0::2], HT[:, 1::2] = _T(H.real), -_T(H.imag)
        return _Prep(**common, compact=True, tri=tri, muT3=mu3 * Tb, e3=_flush(np.exp(mu3 * Tb), 0.0),
                     TqpT=_T(np.concatenate([Tq, Tp], axis=1)), quad=quad, HT=HT, q0=q0, q2=q2)
    # large models: the pair kernel in real coordinates (conjugate partners: LAPACK returns exact pairs)
    kern, cidx, imag = _pair_coordinates(lam, sig, Tb, I, J, pidx)
    L, resid = _low_rank(kern, cap=I.size // 4) if LOW_RANK else (None, None)
    M = _dense_kernel(kern, budget) if L is None else None
    Rc = np.take_along_axis(Rsym, cidx[:, None, :], axis=2)
    G1, G2 = np.where(imag[:, None, :], Rc.imag, Rc.real), np.where(imag[:, None, :], Rc.real, -Rc.imag)
    mu3 = lam[:, :, None] + sig[:, None, :]
    mu3T = mu3 * Tb[:, :, None]
    e3 = _flush(np.exp(mu3T), 0.0)
    live3 = _live(e3)
    absGE = None if L is None else _T(np.concatenate([np.abs(G1), np.abs(G2)], 1) * np.sqrt(resid)[:, None])
    return _Prep(**common, compact=False, mu3T=mu3T, a3=np.ascontiguousarray(mu3T.real),
                 b3=np.ascontiguousarray(mu3T.imag), a2=mu3T.real ** 2, e3=e3,
                 live3=np.arange(e3.shape[-1]) if live3 is None else live3,
                 M=M, L=L, absGE=absGE, cidx=cidx, G1=G1, G2=G2)


class _Workspace:
    """Buffers reused by the chunks of one evaluation: the large per-frequency arrays are written
    into these (``out=``) instead of fresh temporaries, so the chunks after the first touch no new
    memory (fresh arrays of a few 100 kB cost page faults: measured 0.6-2 ms of system time per
    chunk of 400-800 frequencies on a paper model, 20-30 % of the call)."""

    def __init__(self):
        self._bufs = {}

    def get(self, name: str, shape: tuple, dtype=complex) -> np.ndarray:
        """An uninitialised array of ``shape``, the same memory at each call with this name
        (names are reused for arrays whose lifetimes do not overlap). ``np.take`` into these
        needs ``mode="clip"`` (the indices are valid): with the default mode numpy buffers ``out``."""
        size = math.prod(shape)
        buf = self._bufs.get(name)
        if buf is None or buf.size < size or buf.dtype != np.dtype(dtype):
            buf = self._bufs[name] = np.empty(size, dtype=dtype)
        return buf[:size].reshape(shape)


def _eval_bytes(n: int, compact: bool) -> tuple[int, int]:
    """Working bytes of one (model, frequency) element: (shared by its rows, per product row)."""
    N, P = 2 * n, n * (2 * n + 1)
    if compact:
        return 16 * 4 * (math.comb(N + 3, 4) + math.comb(N + 2, 3)) + 16 * 8 * P, 16 * 40
    return 16 * (6 * N * P + 4 * P), 16 * 2 * P + 8 * 3 * P + 16 * (40 + N)


def _evaluate(pr: _Prep, omega, Z, *, return_mean: bool, budget: int = MEMORY_BUDGET, work: _Workspace | None = None):
    """Mean squares (and means) of the 3n products for B models x F frequencies.

    ``omega`` (B, F) [rad/s], ``Z`` (B, F, n) steady amplitudes [m] (the force enters
    through them only). Returns ``ms`` (B, F, 3n), ``mean`` (B, F, 3n) or None, and the
    guard's verdict ``redo`` (B, F). Every sum over modes is a matrix product of a
    per-frequency vector (B, F, .) with a model tensor (B, ., 3n) (module docstring):
    with ``Bp_k = alpha u_k (a_p Rq_k + a_q Rp_k)`` and ``S[x, y]`` of :func:`_pairsum`,
    ``sum_kl Bp_k Bp_l K_kl = alpha^2 (a_p^2 S[Rq,Rq] + 2 a_p a_q S[Rp,Rq] + a_q^2 S[Rp,Rp]) . K``.
    """
    B, F = omega.shape
    n = pr.n
    N = 2 * n
    p, j = _rows(n)
    q = _ORDERS[KINDS[0]][2]
    ws = work if work is not None else _Workspace()
    Tb = pr.T[:, None]                                                 # (B, 1)
    w = omega
    mm = np.matmul
    x0 = -np.concatenate([Z.imag, w[..., None] * Z.real], axis=-1)     # x_tr(0), (B, F, N)
    u = mm(x0.astype(complex), pr.VinvT)                               # modal amplitudes (B, F, N)
    # normalised, u = s uh with |uh| <= 1, tiny entries flushed: no subnormal numbers in the products below
    s = np.max(np.abs(u), axis=-1, keepdims=True)
    s = np.where(s > 0, s, 1.0)
    u = u / s
    u[np.abs(u) < _FLUSH] = 0.0
    s2 = s * s
    iw = 1j * w[..., None]
    Zr = Z[..., j]                                                     # (B, F, R)
    ap = iw**p * Zr / 2j
    aq = iw**q * Zr / 2j
    al = pr.alpha[:, None, :]
    A2 = al * ap * aq
    A0 = 2.0 * al * (ap * np.conj(aq)).real
    # per-frequency kernels (module docstring)
    wT = w * Tb
    e1 = np.exp(1j * wT)[..., None]
    lamT = pr.lam[:, None] * Tb[:, :, None]
    liveL, liveS = _live(pr.eL), _live(pr.eS)
    E1p = _kernel(e1, pr.eL[:, None], lamT + 1j * wT[..., None], liveL)
    E1m = _kernel(np.conj(e1), pr.eL[:, None], lamT - 1j * wT[..., None], liveL)
    E3 = _kernel(e1**3, pr.eL[:, None], lamT + 3j * wT[..., None], liveL)
    E2 = _kernel(e1**2, pr.eS[:, None], pr.sig[:, None] * Tb[:, :, None] + 2j * wT[..., None], liveS)
    phi2, phi4 = phi(2j * wT)[..., None], phi(4j * wT)[..., None]
    W = np.take(u, pr.I, axis=-1, mode="clip", out=ws.get("W", (B, F, pr.I.size)))  # (B, F, P)
    W *= np.take(u, pr.J, axis=-1, mode="clip", out=ws.get("b", W.shape))
    # P0^2
    ms = A0**2 + 2.0 * np.abs(A2) ** 2 + 2.0 * (A2 * A2 * phi4 + 2.0 * A2 * A0 * phi2).real
    # 2 P0 P1 = 4 Re sum_k Bp_k (A2 E3 + A0 E1p + conj(A2) E1m)_k: one product for the three kernels
    R = 3 * n
    uE = ws.get("uE", (B, 3, F, N))
    for i, E in enumerate((E3, E1p, E1m)):
        np.multiply(u, E, out=uE[:, i])
    uE = mm(uE.reshape(B, 3 * F, N), pr.RqpT1, out=ws.get("uER", (B, 3 * F, 2 * R))).reshape(B, 3, F, 2 * R)
    uE *= s[:, None]
    uq3, uq1, uqm = uE[:, 0, :, :R], uE[:, 1, :, :R], uE[:, 2, :, :R]
    up3, up1, upm = uE[:, 0, :, R:], uE[:, 1, :, R:], uE[:, 2, :, R:]
    ms += 4.0 * (ap * (A2 * uq3 + A0 * uq1 + np.conj(A2) * uqm) + aq * (A2 * up3 + A0 * up1 + np.conj(A2) * upm)).real
    # 2 P0 P2 and P1^2: pair sums with the kernels phi((2iw + sigma) T) and phi(sigma T), one product
    E2 *= W
    WK2 = mm(E2, pr.pairT, out=ws.get("WK2", (B, F, 4 * R)))                   # Rsym | Sqq | Spq | Spp
    WK0 = mm(W, pr.pairT0, out=ws.get("WK0", (B, F, 4 * R)))
    WK2 *= s2
    WK0 *= s2
    DE2, DP0 = WK2[..., :R], WK0[..., :R].real
    ms += 4.0 * (A2 * DE2).real + 2.0 * A0 * DP0
    ms += 2.0 * (ap * ap * WK2[..., R:2 * R] + 2.0 * ap * aq * WK2[..., 2 * R:3 * R] + aq * aq * WK2[..., 3 * R:]).real
    ms += 2.0 * (np.abs(ap) ** 2 * WK0[..., R:2 * R] + 2.0 * (ap * np.conj(aq)).real * WK0[..., 2 * R:3 * R]
                 + np.abs(aq) ** 2 * WK0[..., 3 * R:]).real
    # guard: S = sum |c| nu (Cauchy-Schwarz), |Bp_k|, |Bm_k| <= alpha |u_k| (|a_p| |Rq_k| + |a_q| |Rp_k|)
    un = mm(np.abs(u) * pr.nu1[:, None], pr.absT[:, :N, :2 * R]) * s
    S = (np.abs(A0) + 2.0 * np.abs(A2) + 2.0 * (np.abs(ap) * un[..., :R] + np.abs(aq) * un[..., R:2 * R])
         + mm(np.abs(W) * pr.nuP[:, None], pr.absT[:, N:, 2 * R:]) * s2)
    mean = None
    if return_mean:
        mean = (A0 + 2.0 * (A2 * phi2).real + DP0
                + (ap * uq1 + aq * up1 + np.conj(ap) * uqm + np.conj(aq) * upm).real)
    del uE, WK2, WK0, un
    if pr.compact:
        t = pr.tri
        U3 = np.take(u, t[0], axis=-1, mode="clip", out=ws.get("a", (B, F, t.shape[1])))
        x3 = np.take(W, _tail_pair(N), axis=-1, mode="clip", out=ws.get("b", U3.shape))
        U3 *= x3
        np.add(pr.muT3[:, None], 1j * wT[..., None], out=x3)
        live3 = _live(pr.e3)
        if live3 is None:
            U3 *= _phi_shifted(e1, pr.e3[:, None], x3)                 # (B, F, Nt)
            sign = 4.0
        else:                                                          # decayed triples: U3 phi = -U3 / x
            keep = U3[..., live3] * -_phi_shifted(e1, pr.e3[:, None, live3], x3[..., live3]) if live3.size else None
            np.divide(U3, x3, out=U3)
            if live3.size:
                U3[..., live3] = keep
            sign = -4.0
        del x3
        V3 = mm(U3, pr.TqpT, out=ws.get("V3", (B, F, 2 * R)))           # 2 P1 P2
        del U3
        V3 *= s * s2
        ms += sign * (ap * V3[..., :R] + aq * V3[..., R:]).real
        del V3
        U4 = np.take(W, pr.q0, axis=-1, mode="clip", out=ws.get("a", (B, F, pr.q0.size)))
        U4 *= np.take(W, pr.q2, axis=-1, mode="clip", out=ws.get("b", U4.shape))
        ms += mm(U4.view(float), pr.HT) * (s2 * s2)                    # P2^2 = Re(U4 . H): (re, im) interleaved
    else:
        Pn = pr.mu3T.shape[-1]
        DE = _pair_kernel_sums(pr, W, wT, e1, ws)
        DE *= (u * (s * s2))[..., None]                                 # sum_P Rsym_P u_k W_P E[k, P]
        ms += 4.0 * (ap * np.einsum("bfkr,bkr->bfr", DE, pr.RqpT1[..., :R])      # 2 P1 P2
                     + aq * np.einsum("bfkr,bkr->bfr", DE, pr.RqpT1[..., R:])).real
        del DE
        Wc = np.take_along_axis(W, pr.cidx[:, None, :], axis=-1)
        w1, w2 = Wc.real[:, :, None, :], Wc.imag[:, :, None, :]
        shared, per_row = _eval_bytes(n, False)
        R = 3 * n
        rows = int(max(1, min(R, (budget // 2 // max(F, 1) - shared) // per_row)))
        for lo in range(0, R, rows):                                   # P2^2 = xi M xi^T
            r = slice(lo, lo + rows)
            xi = pr.G1[:, None, r] * w1 + pr.G2[:, None, r] * w2      # (B, F, r, P)
            if pr.L is None:
                Y = mm(xi.reshape(B, -1, xi.shape[-1]), pr.M).reshape(xi.shape)
                ms[..., r] += np.einsum("bfrp,bfrp->bfr", Y, xi) * (s2 * s2)
            else:                                                      # xi L L^T xi^T = |xi L|^2
                Y = mm(xi.reshape(B, -1, xi.shape[-1]), pr.L).reshape(xi.shape[:-1] + (-1,))
                ms[..., r] += np.einsum("bfrk,bfrk->bfr", Y, Y) * (s2 * s2)
            del Y, xi
    with np.errstate(invalid="ignore"):
        floor = FLOOR * ms.reshape(B, F, len(KINDS), n).max(axis=-1, keepdims=True)
        floor = np.broadcast_to(floor, (B, F, len(KINDS), n)).reshape(ms.shape)
        bound = _EPS * S * S
        if not pr.compact and pr.L is not None:                            # the factor's truncation (_low_rank):
            trunc = mm(np.abs(w1[:, :, 0]), pr.absGE[..., :R]) + mm(np.abs(w2[:, :, 0]), pr.absGE[..., R:])
            bound += (trunc * s2) ** 2                                     # (sum_i |xi_i| sqrt(E_ii))^2
        redo = ~np.all(bound <= TOLERANCE * np.maximum(ms, floor), axis=-1) | pr.bad[:, None]
    return ms, mean, redo


def _pair_kernel_sums(pr: _Prep, W, wT, e1, ws: _Workspace) -> np.ndarray:
    """``sum_P Rsym[r, P] W_P E[k, P]``, ``E[k, P] = phi((iw + l_k + sigma_P) T)``: (B, F, N, R) (P1 P2).

    Where ``e^{(l_k + sigma_P) T}`` has decayed to 0 (nearly all pairs at T = 300 s on the
    chains: 14 of 3240 columns live at n = 40), ``E = -1/x`` with ``x = a + ib``,
    ``a = Re(l_k + sigma_P) T`` (the model's) and ``b = Im(l_k + sigma_P) T + wT``, is
    ``(-a + ib) / (a^2 + b^2)`` in real arithmetic (no complex division); the live columns
    (``pr.live3``) take :func:`_phi_shifted`. The eigenvalues k go in blocks of about
    ``4 CHUNK_BYTES`` of kernel, each contracted with ``Rsym`` at once (one complex matrix
    product, ``6 n^4`` per frequency in all). ``W`` (B, F, P) [per the normalised
    amplitudes], ``wT`` (B, F), ``e1`` (B, F, 1).
    """
    B, F, Pn = W.shape
    N = pr.lam.shape[1]
    R = pr.alpha.shape[1]
    kb = int(max(1, min(N, 4 * CHUNK_BYTES // (16 * B * F * Pn))))
    live = pr.live3
    Wb = W[:, :, None, :]
    wT4 = wT[:, :, None, None]
    out = ws.get("DE", (B, F, N, R))
    for lo in range(0, N, kb):
        hi = min(lo + kb, N)
        shape = (B, F, hi - lo, Pn)
        b = ws.get("kb", shape, float)
        np.add(pr.b3[:, None, lo:hi], wT4, out=b)
        d = ws.get("kd", shape, float)
        np.multiply(b, b, out=d)
        d += pr.a2[:, None, lo:hi]
        np.divide(-1.0, d, out=d)                                           # -1 / |x|^2
        X = ws.get("kX", shape)                                             # -1/x = -conj(x) / |x|^2
        np.multiply(pr.a3[:, None, lo:hi], d, out=X.real)
        np.multiply(b, d, out=X.imag)
        np.negative(X.imag, out=X.imag)
        X *= Wb
        if live.size:
            X[..., live] = W[:, :, None, live] * _phi_shifted(
                e1[..., None], pr.e3[:, None, lo:hi][..., live], pr.mu3T[:, None, lo:hi][..., live] + 1j * wT4)
        DEk = np.matmul(X.reshape(B, -1, Pn), pr.pairT[:, :, :R], out=ws.get("kDE", (B, F * (hi - lo), R)))
        out[:, :, lo:hi] = DEk.reshape(B, F, hi - lo, R)
    return out


@functools.lru_cache(maxsize=16)
def _pairs_of_cached(N: int, start: int) -> np.ndarray:
    """Pair index of positions (start, start + 1) of each sorted quadruple."""
    qd = _multisets(N, 4)
    I, J = np.triu_indices(N)
    pidx = np.zeros((N, N), dtype=np.intp)
    pidx[I, J] = pidx[J, I] = np.arange(I.size)
    return pidx[qd[start], qd[start + 1]]


@functools.lru_cache(maxsize=16)
def _tail_pair(N: int) -> np.ndarray:
    """Pair index of the last two of each sorted triple (U3 = u_a W_bc)."""
    t = _multisets(N, 3)
    I, J = np.triu_indices(N)
    pidx = np.zeros((N, N), dtype=np.intp)
    pidx[I, J] = pidx[J, I] = np.arange(I.size)
    return pidx[t[1], t[2]]


def lyapunov_window(m, C, K, omega, force, T, *, return_mean: bool = False):
    """The window measure of one system without eigenvectors: Sylvester and Lyapunov equations.

    With ``x(t) = e^{At} x_tr(0)`` the transient and ``y = (x_k x_l)_{k <= l}`` its pair
    products (``y' = B2 y``, ``B2`` the action of ``A (+) A`` on the pairs), the integrals the
    module docstring needs are, for ``L_s = (1/T) int_0^T e^{isw t} (.) dt``,

        (A + isw) L_s[x] = (e^{iswT} x(T) - x(0)) / T                     s = 1, 3, -1
        (A + isw) L_s[x x^T] + L_s[x x^T] A^T = [e^{isw t} x x^T]_0^T / T     s = 0, 2
        (B2 + iw) L_1[y x^T] + L_1[y x^T] A^T = [e^{iw t} y x^T]_0^T / T
        B2 L_0[y y^T] + L_0[y y^T] B2^T = [y y^T]_0^T / T

    (differentiate the integrand and integrate over [0, T]); ``x(T)`` is the matrix
    exponential's, or 0 once the slowest mode has decayed by ``e^-100``. Every damped
    model has these equations non-singular; the Bartels-Stewart solvers are backward
    stable, so nearly repeated or defective eigenvalues cost no accuracy. Cost
    ``O((2n^2)^3)``, memory ``O(n^4)``, independent of T and w.

    Parameters
    ----------
    m : ndarray, shape (n,)
    C, K : ndarray, shape (n, n)
    omega, T : float
    force : ndarray, shape (n,)

    Returns
    -------
    dict of str to ndarray, shape (n,)
        As :func:`window_powers` for one element.

    Examples
    --------
    A critically damped oscillator (a defective eigenvalue, no eigenvector basis):

    >>> p = lyapunov_window(np.array([1.0]), np.array([[200.0]]), np.array([[1e4]]), 62.8, np.array([1.0]), 0.5)
    >>> round(float(p["elasticity"][0]), 12)
    0.001121201532
    """
    import scipy.linalg

    m, C, K, force = (np.asarray(x, dtype=float) for x in (m, C, K, force))
    omega, T = float(omega), float(T)
    n = m.size
    N = 2 * n
    Z = np.linalg.solve(K - omega**2 * np.diag(m) + 1j * omega * C, force.astype(complex))
    A = _state_matrix(m, C, K)
    x0 = -np.concatenate([Z.imag, omega * Z.real])
    # work in balanced coordinates x = D xb (a diagonal similarity: better conditioned equations)
    _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    A = A * scale[None, :] / scale[:, None]
    x0 = x0 / scale
    decay = float(np.min(-np.linalg.eigvals(A).real))
    xT = np.zeros(N) if decay * T > _DECAYED else scipy.linalg.expm(A * T) @ x0
    I, J = np.triu_indices(N)
    P = I.size
    pidx = np.zeros((N, N), dtype=np.intp)
    pidx[I, J] = pidx[J, I] = np.arange(P)
    B2 = np.zeros((P, P))
    rows = np.arange(P)[:, None]
    cols = np.arange(N)[None, :]
    np.add.at(B2, (rows, pidx[cols, J[:, None]]), A[I, :])               # (x_k' x_l): sum_m A_km x_m x_l
    np.add.at(B2, (rows, pidx[I[:, None], cols]), A[J, :])               # (x_k x_l'): sum_m A_lm x_k x_m
    _, (sy, _) = scipy.linalg.matrix_balance(B2, permute=False, separate=True)
    B2 = B2 * sy[None, :] / sy[:, None]                                  # balanced pairs y = Dy yb
    y0, yT = x0[I] * x0[J] / sy, xT[I] * xT[J] / sy
    eye = np.eye(N)

    def e(s):
        return np.exp(1j * s * omega * T)

    L1 = {s: np.linalg.solve(A + 1j * s * omega * eye, (e(s) * xT - x0) / T) for s in (1, 3, -1)}
    At = A.T.astype(complex)      # complex: scipy's solver mixes a real quasi-triangular Schur form otherwise
    L2 = {s: scipy.linalg.solve_sylvester(A + 1j * s * omega * eye, At,
                                          (e(s) * np.outer(xT, xT) - np.outer(x0, x0)) / T) for s in (0, 2)}
    L3 = scipy.linalg.solve_sylvester(B2 + 1j * omega * np.eye(P), At, (e(1) * np.outer(yT, xT) - np.outer(y0, x0)) / T)
    L4 = scipy.linalg.solve_continuous_lyapunov(B2, (np.outer(yT, yT) - np.outer(y0, y0)) / T)
    p, j = _rows(n)
    q = _ORDERS[KINDS[0]][2]
    alpha = np.concatenate([m, np.diag(C), np.diag(K)])
    rowsel = [np.eye(N)[j] * scale, np.eye(N)[n + j] * scale, A[n + j, :] * scale[n + j, None]]   # c_p . xb
    cp = np.choose(p[:, None], rowsel)                                  # (R, N): derivative p of z_j = c_p . x
    cq = rowsel[q]
    ap = (1j * omega) ** p * Z[j] / 2j
    aq = (1j * omega) ** q * Z[j] / 2j
    A2, A0 = alpha * ap * aq, 2.0 * alpha * (ap * np.conj(aq)).real
    beta = alpha[:, None] * (ap[:, None] * cq + aq[:, None] * cp)        # P1 = sum_s e^{isw t} beta_s . x
    g = alpha[:, None] * (cp[:, I] * cq[:, J] + cp[:, J] * cq[:, I]) * np.where(I == J, 0.5, 1.0)   # P2 = g . y
    gb = g * sy                                                         # P2 = gb . yb
    phi2, phi4 = phi(2j * omega * T), phi(4j * omega * T)
    ms = A0**2 + 2 * np.abs(A2) ** 2 + 2 * (A2 * A2 * phi4 + 2 * A2 * A0 * phi2).real
    ms += 4 * (beta @ L1[3] * A2 + beta @ L1[1] * A0 + beta @ L1[-1] * np.conj(A2)).real
    G0, G2 = g @ L2[0][I, J], g @ L2[2][I, J]                            # <Gamma, L_s[x x^T]>
    ms += 2 * A0 * G0.real + 4 * (A2 * G2).real
    ms += 2 * np.einsum("rk,kl,rl->r", beta, L2[2], beta).real + 2 * np.einsum("rk,kl,rl->r", beta, L2[0], np.conj(beta)).real
    ms += 4 * np.einsum("rp,pk,rk->r", gb, L3, beta).real
    ms += np.einsum("rp,pq,rq->r", gb, L4, gb)
    out = {}
    rms = np.sqrt(np.maximum(ms, 0.0))
    mean = A0 + 2 * (A2 * phi2).real + 2 * (beta @ L1[1]).real + G0.real if return_mean else None
    for i, kind in enumerate(KINDS):
        out[kind] = rms[i * n:(i + 1) * n]
        if return_mean:
            out[f"{kind}_mean"] = mean[i * n:(i + 1) * n]
    return out


#: Largest number of Gauss-Legendre panels the fallback spends before turning to :func:`lyapunov_window`.
QUADRATURE_PANELS = 100_000


def _exact(m, C, K, omega, force, T, *, return_mean):
    """The fallback of one element: :func:`quadrature_window` (exact to rounding) where it takes at
    most :data:`QUADRATURE_PANELS` panels, else :func:`lyapunov_window` (bounded whatever T)."""
    from ..errors import HarmonicError

    try:
        return quadrature_window(m, C, K, omega, force, T, return_mean=return_mean, max_panels=QUADRATURE_PANELS)
    except HarmonicError:
        return lyapunov_window(m, C, K, omega, force, T, return_mean=return_mean)


def _budget_models(n: int, budget: int) -> int:
    return max(1, int(budget // 2 // _prep_bytes(n, _is_compact(n, budget))))


def _budget_freqs(n: int, budget: int) -> int:
    shared, per_row = _eval_bytes(n, _is_compact(n, budget))
    return max(1, int(budget // 4 // (shared + 3 * n * per_row)))


#: Bytes of the largest per-frequency array of one chunk (the quadruple products, or the pair kernel
#: rows of the large models): chunks of frequencies this size stay in the cache between the element
#: operations (measured on the paper models: 2000 frequencies in one chunk 1.6x the time of chunks of 512).
CHUNK_BYTES = 2**21


def _cache_freqs(n: int, budget: int) -> int:
    """Frequencies per chunk (all models of a batch together) so that the largest array is :data:`CHUNK_BYTES`."""
    N = 2 * n
    widest = math.comb(N + 3, 4) if _is_compact(n, budget) else N * n * (N + 1)
    return max(16, CHUNK_BYTES // (16 * widest))


def _window_batch(m, C, K, T, omega, Z, *, return_mean, budget):
    """Mean squares of B models of one structure (one connected component) x F frequencies each.

    m (B, n), C, K (B, n, n), T (B,), omega (B, F), Z (B, F, n). Returns ms (B, F, 3n),
    mean or None, redo (B, F).
    """
    B, F = omega.shape
    n = m.shape[1]
    ms = np.empty((B, F, 3 * n))
    mean = np.empty((B, F, 3 * n)) if return_mean else None
    redo = np.empty((B, F), dtype=bool)
    per_model = _budget_models(n, budget)
    for lo in range(0, B, per_model):
        rows = np.arange(lo, min(lo + per_model, B))
        for g, pr in _prepare_groups(m[rows], C[rows], K[rows], T[rows], budget=budget):
            r = rows[g]
            out = np.empty((r.size, F, 3 * n)), np.empty((r.size, F, 3 * n)) if return_mean else None
            rd = np.empty((r.size, F), dtype=bool)
            _run(pr, omega[r], Z[r], out[0], out[1], rd, return_mean, budget)
            ms[r], redo[r] = out[0], rd
            if return_mean:
                mean[r] = out[1]
    return ms, mean, redo


def _run(pr, omega, Z, ms, mean, redo, return_mean, budget):
    """Evaluate a prepared batch over its frequencies in chunks (results written into ms, mean, redo)."""
    B, F = omega.shape
    chunk = max(1, min(_budget_freqs(pr.n, budget), _cache_freqs(pr.n, budget)) // B)
    with blas_threads(BLAS_THREADS):
        _run_chunks(pr, omega, Z, ms, mean, redo, return_mean, budget, chunk)


def _run_chunks(pr, omega, Z, ms, mean, redo, return_mean, budget, chunk):
    F = omega.shape[1]
    work = _Workspace()
    for lo in range(0, F, chunk):
        fs = slice(lo, lo + chunk)
        a, b, c = _evaluate(pr, omega[:, fs], Z[:, fs], return_mean=return_mean, budget=budget, work=work)
        ms[:, fs], redo[:, fs] = a, c
        if return_mean:
            mean[:, fs] = b


@dataclass(frozen=True, eq=False)
class WindowModel:
    """A model prepared for the window measure over [0, T] (:func:`prepare_window`).

    Attributes
    ----------
    m : ndarray, shape (n,)
    C, K : ndarray, shape (n, n)
    T : float
        Window length [s].
    parts : tuple of (ndarray of int, _Prep)
        The connected components (points, prepared decomposition).
    """

    m: np.ndarray
    C: np.ndarray
    K: np.ndarray
    T: float
    parts: tuple
    budget: int = MEMORY_BUDGET

    def powers(self, omega, force, *, return_mean: bool = False) -> dict:
        """RMS powers over [0, T] from rest for a sine force at each angular frequency.

        Parameters
        ----------
        omega : array_like, shape (F,)
            Angular frequencies [rad/s].
        force : array_like, shape (n,) or (F, n)
            Force amplitude on each point [N].
        return_mean : bool, keyword-only

        Returns
        -------
        dict of str to ndarray
            As :func:`window_powers`: ``"inertia"``, ``"loss"``, ``"elasticity"`` (F, n) [W],
            ``"displacement"`` (F, n) [m], ``"recomputed"`` (F,), means with ``return_mean``.

        Examples
        --------
        >>> wm = prepare_window(np.array([2.0]), np.array([[4.0]]), np.array([[800.0]]), 300.0)
        >>> p = wm.powers([30.0, 40.0], np.array([1.0]))
        >>> p["loss"].shape, bool(p["recomputed"].any())
        ((2, 1), False)
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=float))
        F = omega.size
        n = self.m.size
        force = np.broadcast_to(np.asarray(force, dtype=float), (F, n))
        Z = displacement(self.m, self.C, self.K, omega, force)
        return _assemble(self.m[None], self.C[None], self.K[None], np.array([self.T]), omega[None], force[None],
                         Z[None], [(idx, pr) for idx, pr in self.parts], np.zeros(1, dtype=np.intp),
                         return_mean=return_mean, budget=self.budget, squeeze=True)


def prepare_window(m, C, K, T, *, budget: int = MEMORY_BUDGET) -> WindowModel:
    """Everything of the window measure that depends on the model and T only, computed once.

    The eigen-decomposition of each connected component (:func:`components`), the
    kernels ``phi`` of the eigenvalue pairs and quadruples (module docstring);
    :meth:`WindowModel.powers` then contracts them with the forcing, frequency by
    frequency, as batched matrix products.

    Parameters
    ----------
    m : array_like, shape (n,)
        Diagonal of the mass matrix [kg].
    C, K : array_like, shape (n, n)
        Damping [N s/m] and stiffness [N/m] matrices.
    T : float
        Window length [s], > 0.
    budget : int, keyword-only
        Working memory bound [bytes] (:data:`MEMORY_BUDGET`).

    Returns
    -------
    WindowModel

    Examples
    --------
    >>> from harmonic.engine.products import steady_powers
    >>> m, C, K = np.array([2.0]), np.array([[4.0]]), np.array([[800.0]])
    >>> wm = prepare_window(m, C, K, 1e4)
    >>> p = wm.powers([30.0], np.array([1.0]))
    >>> Z = displacement(m, C, K, 30.0, np.array([1.0]))
    >>> bool(np.isclose(p["loss"][0], steady_powers(Z, 30.0, m, [4.0], [800.0])["loss"], rtol=1e-2))
    True
    """
    m, C, K = (np.asarray(x, dtype=float) for x in (m, C, K))
    T = _check_T(T)
    parts = []
    off = (C != 0) | (K != 0)
    for idx in components(off):
        parts.append((idx, _prepare(m[None, idx], C[None][:, idx][:, :, idx], K[None][:, idx][:, :, idx],
                                    np.array([T]), budget=budget)))
    return WindowModel(m=m, C=C, K=K, T=T, parts=tuple(parts), budget=budget)


def _check_T(T) -> float:
    from ..errors import HarmonicError

    T = float(T)
    if not (math.isfinite(T) and T > 0):
        raise HarmonicError(f"window: T must be > 0 and finite, got {T:g}")
    return T


def _assemble(m, C, K, T, omega, force, Z, parts, group, *, return_mean, budget, squeeze=False):
    """Outputs of Bm models x F frequencies (``m`` (Bm, n) ..., ``omega`` (Bm, F), ``Z`` (Bm, F, n)).

    ``parts``: list of (points, prepared batch or None) of the components; ``group``:
    the models (rows of m) these parts belong to.
    """
    Bm, F = omega.shape
    n = m.shape[1]
    keys = list(KINDS) + ([f"{k}_mean" for k in KINDS] if return_mean else [])
    out = {k: np.zeros((Bm, F, n)) for k in keys}
    redo = np.zeros((Bm, F), dtype=bool)
    for idx, pr in parts:
        g = group
        fz = force[g][..., idx]
        if not np.any(fz):                       # no force on this component: exactly at rest
            Z[np.ix_(g, np.arange(F), idx)] = 0.0
            continue
        Zc = Z[g][..., idx]
        nc = idx.size
        if pr is None:
            ms, mean, rd = _window_batch(m[g][:, idx], C[g][:, idx][:, :, idx], K[g][:, idx][:, :, idx], T[g],
                                         omega[g], Zc, return_mean=return_mean, budget=budget)
        else:
            ms = np.empty((g.size, F, 3 * nc))
            mean = np.empty((g.size, F, 3 * nc)) if return_mean else None
            rd = np.empty((g.size, F), dtype=bool)
            _run(pr, omega[g], Zc, ms, mean, rd, return_mean, budget)
        rms = np.sqrt(np.maximum(ms, 0.0))
        for i, kind in enumerate(KINDS):
            out[kind][np.ix_(g, np.arange(F), idx)] = rms[..., i * nc:(i + 1) * nc]
            if return_mean:
                out[f"{kind}_mean"][np.ix_(g, np.arange(F), idx)] = mean[..., i * nc:(i + 1) * nc]
        for bi, f in zip(*np.nonzero(rd)):
            b = g[bi]
            exact = _exact(m[b][idx], C[b][np.ix_(idx, idx)], K[b][np.ix_(idx, idx)], omega[b, f],
                           force[b, f][idx], T[b], return_mean=return_mean)
            for key, value in exact.items():
                out[key][b, f, idx] = value
        redo[g] |= rd
    out["displacement"] = Z
    out["recomputed"] = redo
    if squeeze:
        return {k: v[0] for k, v in out.items()}
    return out


def window_powers(m, C, K, omega, force, T, *, return_mean: bool = False):
    """RMS powers of inertia, loss and elasticity over [0, T] from rest.

    The models (the broadcast of m, C, K and T) are prepared once each
    (:func:`prepare_window`: grouped by the pattern of their non-zero entries, batched)
    and evaluated at all their frequencies as batched matrix products, in chunks of at
    most :data:`MEMORY_BUDGET` bytes of working memory.

    Parameters
    ----------
    m : array_like, shape (..., n)
        Diagonal of the mass matrix [kg] (tool mass included).
    C, K : array_like, shape (..., n, n)
        Damping [N s/m] and stiffness [N/m] matrices.
    omega : array_like, shape (...)
        Angular frequency of the sine force [rad/s].
    force : array_like, shape (..., n)
        Force amplitude on each point [N].
    T : array_like, shape (...)
        Window length [s], > 0.
    return_mean : bool, keyword-only
        Also return the means of the products over the window.

    Returns
    -------
    dict of str to ndarray, shape (..., n)
        ``"inertia"``, ``"loss"``, ``"elasticity"`` RMS [W]; with ``return_mean``
        also ``"inertia_mean"`` etc. [W]; ``"displacement"`` (..., n), the
        steady-state amplitudes Z [m] solved on the way; and ``"recomputed"``
        (...,), True where the accuracy guard sent the element to
        :func:`lyapunov_window`. Points with no path to a force are exactly 0.

    Examples
    --------
    A long window tends to the steady state (here within 1 %):

    >>> from harmonic.engine.products import steady_powers
    >>> m, C, K, w, f = np.array([2.0]), np.array([[4.0]]), np.array([[800.0]]), 30.0, np.array([1.0])
    >>> p = window_powers(m, C, K, w, f, 1e4)
    >>> Z = displacement(m, C, K, w, f)
    >>> bool(np.isclose(p["loss"], steady_powers(Z, w, m, [4.0], [800.0])["loss"], rtol=1e-2))
    True
    """
    from ..errors import HarmonicError

    m = np.asarray(m, dtype=float)
    C = np.asarray(C, dtype=float)
    K = np.asarray(K, dtype=float)
    n = m.shape[-1]
    omega, force, T = (np.asarray(x, dtype=float) for x in (omega, force, T))
    bad = ~(np.isfinite(T) & (T > 0))
    if bad.any():
        raise HarmonicError(f"window: T must be > 0 and finite, got {float(T[bad].flat[0]):g}")
    mshape = np.broadcast_shapes(m.shape[:-1], C.shape[:-2], K.shape[:-2], T.shape)
    shape = np.broadcast_shapes(mshape, omega.shape, force.shape[:-1])
    size = int(np.prod(shape, dtype=np.int64))
    msize = int(np.prod(mshape, dtype=np.int64))
    # group the output elements by model: each model index occurs size / msize times
    which = np.broadcast_to(np.arange(msize).reshape(mshape), shape).ravel()
    order = np.argsort(which, kind="stable")
    F = size // max(msize, 1)
    mm = np.broadcast_to(m, mshape + (n,)).reshape(msize, n)
    CC = np.broadcast_to(C, mshape + (n, n)).reshape(msize, n, n)
    KK = np.broadcast_to(K, mshape + (n, n)).reshape(msize, n, n)
    TT = np.broadcast_to(T, mshape).reshape(msize)
    om = np.broadcast_to(omega, shape).ravel()[order].reshape(msize, F)
    fo = np.broadcast_to(force, shape + (n,)).reshape(size, n)[order].reshape(msize, F, n)
    Z = displacement(mm[:, None], CC[:, None], KK[:, None], om, fo)
    keys = list(KINDS) + ([f"{k}_mean" for k in KINDS] if return_mean else [])
    res = {k: np.zeros((msize, F, n)) for k in keys}
    res["recomputed"] = np.zeros((msize, F), dtype=bool)
    off = (CC != 0) | (KK != 0)
    patterns, inverse = np.unique(off.reshape(msize, -1), axis=0, return_inverse=True)
    for u, pat in enumerate(patterns):
        group = np.flatnonzero(inverse.ravel() == u)
        parts = [(idx, None) for idx in components(pat.reshape(n, n))]
        got = _assemble(mm, CC, KK, TT, om, fo, Z, parts, group, return_mean=return_mean, budget=MEMORY_BUDGET)
        for k in res:
            res[k][group] = got[k][group]
    _resonant(mm, CC, KK, TT, om, fo, res, return_mean)
    res["displacement"] = Z
    out = {}
    for k, v in res.items():
        flat = np.empty((size,) + v.shape[2:], dtype=v.dtype)
        flat[order] = v.reshape((size,) + v.shape[2:])
        out[k] = flat.reshape(shape + v.shape[2:])
    return out


#: Where a mode has ``|i w - lambda| T < RESONANT`` (T at least a period) the modal sums (a large periodic
#: part and a large transient that cancel) give way to :func:`harmonic.engine.periodic.window_integrals`: closed forms with
#: the secular terms, nothing cancels (a lightly damped or undamped mode driven at its frequency).
RESONANT = 1e-2


def _resonant(mm, CC, KK, TT, om, fo, res, return_mean):
    """Recompute in place, exactly, the (model, frequency) elements within :data:`RESONANT` of a mode."""
    from .periodic import Forcing, window_integrals

    n = mm.shape[-1]
    for i in range(mm.shape[0]):
        A = _state_matrix(mm[i], CC[i], KK[i])
        lam = np.linalg.eigvals(A)
        gap = np.min(np.abs(1j * om[i][:, None] - lam[None, :]), axis=1) * TT[i]
        for f in np.flatnonzero((gap < RESONANT) & (om[i] * TT[i] >= 2 * np.pi)):     # a period or more
            load = fo[i, f] / mm[i]
            b = np.concatenate([np.zeros(n), load])[None]
            Cd, Kd = np.diag(CC[i]), np.diag(KK[i])

            def integrand(x, force, i=i, load=load, Cd=Cd, Kd=Kd):
                z, v = x[..., :n], x[..., n:]
                a = x @ A[n:].T + force[..., None] * load
                p = np.concatenate([mm[i] * a * v, Cd * v * v, Kd * z * v], axis=-1)
                return np.concatenate([p * p, p], axis=-1)

            I = window_integrals(A[None], b, integrand, Forcing.harmonic(float(om[i, f]), [1], [1.0]),
                                 float(TT[i]))[0] / TT[i]
            for j, kind in enumerate(KINDS):
                res[kind][i, f] = np.sqrt(np.maximum(I[j * n:(j + 1) * n], 0.0))
                if return_mean:
                    res[f"{kind}_mean"][i, f] = I[(3 + j) * n:(4 + j) * n]
            res["recomputed"][i, f] = True


def quadrature_window(m, C, K, omega, force, T, *, return_mean: bool = False, nodes: int = 16,
                      max_panels: int = 4_000_000):
    """The window measure of one system by Gauss-Legendre quadrature of the exact signal.

    The response from rest is ``x(t) = x_ss(t) + e^{At} x_tr(0)`` (module docstring);
    the transient is advanced with the matrix exponential over panels of length h,
    ``x_tr(t_p + tau_i) = e^{A tau_i} e^{A h p} x_tr(0)``, so no eigenvectors enter.
    On ``[0, t1]``, ``t1 = min(T, 50 / decay)`` (decay: the slowest modal decay rate),
    each panel carries ``nodes`` Gauss-Legendre nodes (exact for polynomials of degree
    ``2 nodes - 1``) and ``h`` keeps ``h * rate <= 4`` for the fastest rate of the
    integrand ``p^2`` (``4 max(w, |l_k|)``): the truncation error is below
    ``2^(2 nodes) / (2 nodes)! ~ 1e-26``. On ``[t1, T]`` the transient is below
    ``e^-50`` and the steady products are integrated in closed form
    (``int_{t1}^{T} e^{sigma t} dt = e^{sigma t1} (T - t1) phi(sigma (T - t1))``).

    Parameters
    ----------
    m : ndarray, shape (n,)
    C, K : ndarray, shape (n, n)
    omega, T : float
    force : ndarray, shape (n,)

    Returns
    -------
    dict of str to ndarray, shape (n,)
        As :func:`window_powers` for one element.

    Examples
    --------
    A critically damped oscillator (a repeated eigenvalue):

    >>> p = quadrature_window(np.array([1.0]), np.array([[200.0]]), np.array([[1e4]]), 62.8, np.array([1.0]), 0.5)
    >>> round(float(p["elasticity"][0]), 12)
    0.001121201532
    """
    import scipy.linalg

    n = m.size
    Z = np.linalg.solve(K - omega**2 * np.diag(m) + 1j * omega * C, force.astype(complex))
    A = _state_matrix(m, C, K)
    lam = np.linalg.eigvals(A)
    decay = float(np.min(-lam.real))
    t1 = float(T) if decay <= 0 else min(float(T), 50.0 / decay)
    rate = 4.0 * max(omega, float(np.max(np.abs(lam))))
    panels = max(1, int(np.ceil(t1 * rate / 4.0)))
    if panels > max_panels:
        from ..errors import HarmonicError

        raise HarmonicError(f"window: T = {float(T):g} s needs {panels} quadrature panels (more than {max_panels}); "
                            "use lyapunov_window or window_powers")
    h = t1 / panels
    x_gl, w_gl = np.polynomial.legendre.leggauss(nodes)
    tau = h * (x_gl + 1.0) / 2.0
    E_tau = scipy.linalg.expm(A[None] * tau[:, None, None])              # (nodes, 2n, 2n)
    block = 1024
    step = scipy.linalg.expm(A * h)
    powers = [np.eye(2 * n)]
    for _ in range(min(block, panels) - 1):
        powers.append(step @ powers[-1])
    powers = np.stack(powers)                                               # (B, 2n, 2n)
    jump = step @ powers[-1]                                               # e^{A h B}
    x0 = -np.concatenate([Z.imag, omega * Z.real])
    diag = {"m": m, "C": np.diag(C), "K": np.diag(K)}
    sums = {kind: np.zeros(n) for kind in _ORDERS}          # int p^2 over [0, t1]
    means = {kind: np.zeros(n) for kind in _ORDERS}         # int p over [0, t1]
    x = x0
    for lo in range(0, panels, powers.shape[0]):            # blocks of panels: bounded memory
        count = min(powers.shape[0], panels - lo)
        xs = powers[:count] @ x                                             # panel starts (count, 2n)
        x = jump @ x
        xt = np.einsum("kab,pb->pka", E_tau, xs).reshape(-1, 2 * n)        # (count*nodes, 2n)
        t = ((lo + np.arange(count))[:, None] * h + tau[None, :]).ravel()
        weights = np.tile(w_gl * h / 2.0, count)
        e = np.exp(1j * omega * t)[:, None]
        z = (Z * e).imag + xt[:, :n]
        v = (1j * omega * Z * e).imag + xt[:, n:]
        acc = (force * np.sin(omega * t)[:, None] - v @ C.T - z @ K.T) / m
        signals = (z, v, acc)
        for kind, (d, p, q) in _ORDERS.items():
            prod = diag[d] * signals[p] * signals[q]
            sums[kind] += weights @ prod**2
            means[kind] += weights @ prod
    # steady tail [t1, T]: the products of the periodic parts, as sums over e^{sigma t}
    span = float(T) - t1
    s_ss = np.array([1j * omega, -1j * omega])
    a_ss = np.stack([Z / 2j, np.conj(Z / 2j)], axis=1)                     # (n, 2)
    I, J = np.triu_indices(2)
    weight = np.where(I == J, 1.0, 2.0)
    sig = s_ss[I] + s_ss[J]
    tail2 = np.exp((sig[:, None] + sig[None, :]) * t1) * span * phi((sig[:, None] + sig[None, :]) * span)
    tail1 = np.exp(sig * t1) * span * phi(sig * span)
    out = {}
    for kind, (d, p, q) in _ORDERS.items():
        u = diag[d][:, None] * a_ss * s_ss**p
        vv = a_ss * s_ss**q
        cp = 0.5 * weight * (u[:, I] * vv[:, J] + u[:, J] * vv[:, I])       # (n, P)
        sq = sums[kind] + np.einsum("jp,pq,jq->j", cp, tail2, cp).real
        out[kind] = np.sqrt(np.maximum(sq, 0.0) / T)
        if return_mean:
            out[f"{kind}_mean"] = (means[kind] + (cp @ tail1).real) / T
    return out
