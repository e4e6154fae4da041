"""Elementwise symmetric elimination for small complex symmetric systems over a batch.

The steady state needs, for every frequency of a dense sweep, the solution of

    D Z = f,   D = K - w^2 M + i w C                             (eq. 3.1, 3.2)

with a small ``n`` (3-6 points here, up to about 10), one right-hand side and a
fixed sparsity pattern. A batched ``np.linalg.solve`` spends most of its time in
per-matrix LAPACK overhead. Here the elimination is written out once per pattern
(a *plan*, built in Python over the ``n x n`` pattern) and executed entry by
entry, each step one vectorised numpy operation over a chunk of the batch
(an array per matrix entry, ``(b,)``), so the work is ``O(fill)`` flops per
frequency at memory speed, with cache-sized chunks.

Derivation
----------
``D`` is complex symmetric (``K``, ``C`` symmetric, ``M`` diagonal), so Gaussian
elimination without interchanges gives ``D = L diag(d) L^T`` (``L`` unit lower
triangular, ``l_ik = D^(k)_ik / d_k``, ``D^(k+1)_ij = D^(k)_ij - l_ik D^(k)_kj``),
and only the upper triangle of each reduced matrix is stored. Then

    y = L^{-1} f,    Z_k = y_k / d_k - sum_{i > k} l_ik Z_i   (k = n-1 ... 0).

The points are reordered so that those carrying a force come last (for one drive
point, ``y = f`` and no forward substitution is needed) and the others by minimum
degree (no fill for chains and trees). Structurally zero entries are never
touched. Pivot reciprocals use ``1/d = conj(d) / |d|^2`` in real arithmetic.

Guard (pivoting)
----------------
Without interchanges the elimination is what partial pivoting does whenever
``|l_ik| <= 1``; it stays accurate while the multipliers are bounded. Each batch
element whose largest multiplier exceeds :data:`GROWTH` (or with a zero or
non-finite pivot, e.g. an undamped system at a resonance) is flagged and solved
again by ``np.linalg.solve`` (LU with partial pivoting). With damping on every
path to the ground (``C`` positive definite), ``-iD`` has a positive definite
Hermitian part ``wC``: no pivot can vanish (Schur complements keep it), and the
flag is raised rarely, if ever, for physical models.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .errors import HarmonicError

__all__ = ["GROWTH", "CHUNK", "EliminationPlan", "make_plan", "solve_symmetric", "default_threads", "as_batch"]

#: Largest multiplier ``|l_ik|`` accepted without falling back to partial pivoting.
GROWTH = 16.0

#: Batch elements per chunk: about 20 work arrays of ``CHUNK`` complex values stay in L2.
CHUNK = 4096


@dataclass(frozen=True)
class EliminationPlan:
    """The symbolic elimination for one sparsity pattern.

    Attributes
    ----------
    order : tuple of int, length n
        Elimination order (original point indices); points with a force come last.
    steps : tuple of (k, tuple of i), length n
        For each pivot ``k`` (in elimination order, original indices) the later
        points ``i`` coupled to it in the reduced matrix (the column of ``L``).
    stored : frozenset of (i, j)
        Entries of the (filled) upper triangle in elimination positions, as
        original-index pairs ``(i, j)`` with ``pos[i] <= pos[j]``.
    rhs : frozenset of int
        Points whose entry of ``y = L^{-1} f`` may be non-zero.
    """

    order: tuple[int, ...]
    steps: tuple[tuple[int, tuple[int, ...]], ...]
    stored: frozenset
    rhs: frozenset


def make_plan(pattern, rhs_pattern) -> EliminationPlan:
    """Elimination plan for a symmetric sparsity pattern and a right-hand-side pattern.

    Parameters
    ----------
    pattern : array_like of bool, shape (n, n)
        Structurally non-zero entries of ``D`` (symmetrised here; the diagonal is
        always non-zero).
    rhs_pattern : array_like of bool, shape (n,)
        Structurally non-zero entries of ``f``.

    Returns
    -------
    EliminationPlan

    Examples
    --------
    A chain driven at its end is eliminated from the other end, without fill:

    >>> chain = np.eye(3, dtype=bool) | np.eye(3, k=1, dtype=bool) | np.eye(3, k=-1, dtype=bool)
    >>> p = make_plan(chain, [False, False, True])
    >>> p.order, p.steps
    ((0, 1, 2), ((0, (1,)), (1, (2,)), (2, ())))
    """
    pat = np.asarray(pattern, dtype=bool)
    n = pat.shape[0]
    adj = {i: {j for j in range(n) if j != i and (pat[i, j] or pat[j, i])} for i in range(n)}
    forced = [bool(x) for x in np.asarray(rhs_pattern, dtype=bool)]
    remaining = set(range(n))
    order: list[int] = []
    while remaining:
        pool = [i for i in remaining if not forced[i]] or sorted(remaining)
        k = min(pool, key=lambda i: (len(adj[i] & remaining), i))   # minimum degree
        nb = adj[k] & remaining
        for i in nb:                                                 # fill of the Schur complement
            adj[i] |= nb - {i}
        order.append(k)
        remaining.remove(k)
    pos = {k: p for p, k in enumerate(order)}
    # symbolic elimination on the ordered pattern
    adj = {i: {j for j in range(n) if j != i and (pat[i, j] or pat[j, i])} for i in range(n)}
    stored = {(i, i) for i in range(n)}
    rhs = {i for i in range(n) if forced[i]}
    steps = []
    for k in order:
        later = tuple(sorted((i for i in adj[k] if pos[i] > pos[k]), key=pos.get))
        for a in later:
            for b in later:
                if pos[a] <= pos[b]:
                    stored.add((a, b))
                if a != b:
                    adj[a].add(b)
            if k in rhs:
                rhs.add(a)
        for i in adj[k]:
            if pos[i] > pos[k]:
                stored.add((k, i))
        steps.append((k, later))
    return EliminationPlan(tuple(order), tuple(steps), frozenset(stored), frozenset(rhs))


def _entry_source(x, batch: tuple[int, ...]):
    """A per-entry batch array: a Python float if constant over the batch, else a flat (size,) view or array."""
    x = np.asarray(x, dtype=float)
    if x.size == 1:
        return float(x.reshape(()))
    full = np.broadcast_to(x, batch)
    return full.reshape(-1) if full.flags.c_contiguous else full


def _take(src, lo: int, hi: int):
    """Chunk ``[lo, hi)`` of an entry source (float stays float)."""
    if isinstance(src, float):
        return src
    if src.ndim == 1:
        return src[lo:hi]
    return src.flat[lo:hi]   # broadcast, non-contiguous: copies only the chunk


def solve_symmetric(m, C, K, omega, force, *, plan: EliminationPlan | None = None, out=None,
                    chunk: int = CHUNK, growth: float = GROWTH, threads: int | None = None,
                    on_chunk: Callable | None = None):
    """Solve ``(K - w^2 diag(m) + i w C) Z = f`` by symmetric elimination, batch-wise.

    Parameters
    ----------
    m : array_like, shape (..., n)
        Diagonal of the mass matrix [kg].
    C, K : array_like, shape (..., n, n)
        Symmetric damping [N s/m] and stiffness [N/m] matrices.
    omega : array_like, shape (...)
        Angular frequency [rad/s].
    force : array_like, shape (..., n)
        Real force amplitudes [N].
    plan : EliminationPlan, optional, keyword-only
        Reuse a plan (default: :func:`make_plan` from the non-zeros of ``K``, ``C``, ``force``).
    out : ndarray, shape (size, n), complex, optional, keyword-only
        Output for the flattened batch (``size`` = product of the batch shape);
        may be a strided view (e.g. a slice of a larger array).
    chunk : int, keyword-only
        Batch elements per step (bounded memory: about ``(20 + 2n) * chunk * 16`` bytes of
        work arrays per thread).
    growth : float, keyword-only
        Largest multiplier accepted before a batch element is re-solved with
        ``np.linalg.solve`` (see the module docstring).
    threads : int, optional, keyword-only
        Worker threads over the chunks (numpy releases the GIL in its loops).
        Default: :func:`default_threads` (1 unless ``HARMONIC_NUM_THREADS`` is
        set). Used only when there are at least two chunks per thread.
    on_chunk : callable, optional, keyword-only
        Called as ``on_chunk(lo, hi, w, Z)`` after each chunk, with the flat
        batch range, ``w`` (b,) [rad/s] (or a float) and the solved block
        ``Z = out[lo:hi]`` (b, n), while it is still in cache (used to compute the
        powers in the same pass, :func:`harmonic.power.steady_response`).

    Returns
    -------
    Z : ndarray, shape (..., n), complex
        Displacement amplitudes [m]. Symmetry is assumed, not checked (see
        :func:`harmonic.solve.displacement`, which checks it).

    Examples
    --------
    Two masses in a chain, driven at the end, against ``np.linalg.solve``:

    >>> m, K, C = np.array([1.0, 2.0]), np.array([[30.0, -20.0], [-20.0, 20.0]]), np.array([[0.3, -0.2], [-0.2, 0.2]])
    >>> w = np.array([1.0, 3.0, 10.0])
    >>> Z = solve_symmetric(m, C, K, w, [0.0, 1.0])
    >>> D = K - w[:, None, None] ** 2 * np.diag(m) + 1j * w[:, None, None] * C
    >>> bool(np.allclose(Z, np.linalg.solve(D, np.array([0.0, 1.0])), rtol=1e-14, atol=0))
    True
    """
    m, C, K, omega, force, batch = as_batch(m, C, K, omega, force)
    n = m.shape[-1]
    size = int(np.prod(batch, dtype=np.int64))
    if plan is None:
        plan = make_plan(_nonzero(K, 2) | _nonzero(C, 2), _nonzero(force, 1))
    src = _Sources(
        k={key: _entry_source(K[..., key[0], key[1]], batch) for key in plan.stored},
        c={key: _entry_source(C[..., key[0], key[1]], batch) for key in plan.stored},
        m=[_entry_source(m[..., i], batch) for i in range(n)],
        f={i: _entry_source(force[..., i], batch) for i in plan.rhs},
        w=_entry_source(omega, batch),
    )
    if out is None:
        out = np.empty((size, n), dtype=complex)
    starts = list(range(0, size, chunk))
    nthreads = min(default_threads() if threads is None else max(int(threads), 1), len(starts) // 2 or 1)

    def work(part):
        ws = _Workspace(plan, min(chunk, size))
        for lo in part:
            hi = min(lo + chunk, size)
            flag = _eliminate(plan, src, lo, hi, ws, out[lo:hi], growth * growth)
            if flag.any():
                idx = lo + np.flatnonzero(flag)
                out[idx] = _fallback(m, C, K, omega, force, batch, idx)
            if on_chunk is not None:
                on_chunk(lo, hi, _take(src.w, lo, hi), out[lo:hi])

    if nthreads == 1:
        work(starts)
    else:
        with ThreadPoolExecutor(nthreads) as pool:
            list(pool.map(work, [starts[t::nthreads] for t in range(nthreads)]))
    return out.reshape(batch + (n,))


def as_batch(m, C, K, omega, force):
    """The inputs as float arrays and their broadcast batch shape.

    Returns ``(m, C, K, omega, force, batch)`` with shapes (..., n), (..., n, n),
    (..., n, n), (...), (..., n) as given and ``batch`` the broadcast of the leading axes.
    """
    m, C, K, omega, force = (np.asarray(x, dtype=float) for x in (m, C, K, omega, force))
    batch = np.broadcast_shapes(m.shape[:-1], C.shape[:-2], K.shape[:-2], omega.shape, force.shape[:-1])
    return m, C, K, omega, force, batch


def default_threads() -> int:
    """Worker threads for the kernels: ``HARMONIC_NUM_THREADS`` if set (``0``: the usable cores), else 1.

    One thread by default: sweeps are often run side by side (design studies,
    dask workers), and the baseline ``np.linalg.solve`` is single-threaded too.

    Examples
    --------
    >>> default_threads() >= 1
    True
    """
    env = os.environ.get("HARMONIC_NUM_THREADS", "").strip()
    if env:
        try:
            value = int(env)
        except ValueError:
            value = -1
        if value < 0:
            raise HarmonicError(f"HARMONIC_NUM_THREADS must be an integer >= 0, got {env!r}")
        if value > 0:
            return value
    else:
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return max(1, cores)


def _nonzero(x: np.ndarray, tail: int) -> np.ndarray:
    """Structural non-zeros of the ``tail`` trailing axes, over all leading batch axes."""
    nz = x != 0
    return np.any(nz, axis=tuple(range(nz.ndim - tail))) if nz.ndim > tail else nz


@dataclass(frozen=True)
class _Sources:
    """Per-entry batch sources (float or flat array) of K, C, m, f and w."""

    k: dict
    c: dict
    m: list
    f: dict
    w: object


class _Workspace:
    """Preallocated work arrays for one thread: no allocation inside the chunk loop."""

    def __init__(self, plan: EliminationPlan, b: int):
        nmult = sum(len(t) for _, t in plan.steps)
        self.c = np.empty((len(plan.stored) + nmult + 2 * len(plan.order) + 1, b), dtype=complex)
        self.r = np.empty((4, b))


def _eliminate(plan: EliminationPlan, src: _Sources, lo: int, hi: int, ws: _Workspace, z_out, g2: float):
    """One chunk: assemble the entries, factorise ``L diag(d) L^T``, substitute into ``z_out`` (b, n).

    Returns the (b,) bool flags of the elements to re-solve with pivoting.
    """
    b = hi - lo
    slots = iter(ws.c[:, :b])
    w2, tmp, tmp2, worst = ws.r[:, :b]
    w = _take(src.w, lo, hi)
    np.multiply(w, w, out=w2)
    E = {}
    for key in plan.stored:                           # D_ij = K_ij - w^2 m_i d_ij + i w C_ij
        e = next(slots)
        kij, cij = _take(src.k[key], lo, hi), _take(src.c[key], lo, hi)
        if key[0] == key[1]:
            np.multiply(w2, _take(src.m[key[0]], lo, hi), out=tmp)
            np.subtract(kij, tmp, out=e.real)
        else:
            e.real[...] = kij
        if isinstance(cij, float) and cij == 0.0:
            e.imag[...] = 0.0
        else:
            np.multiply(w, cij, out=e.imag)
        E[key] = e
    y = {i: _take(src.f[i], lo, hi) for i in plan.rhs}
    L, R = {}, {}
    worst[...] = 0.0
    cz = next(slots)
    for k, later in plan.steps:
        d = E[k, k]
        np.multiply(d.real, d.real, out=tmp)
        np.multiply(d.imag, d.imag, out=tmp2)
        np.add(tmp, tmp2, out=tmp)                    # |d|^2
        np.divide(1.0, tmp, out=tmp)
        r = next(slots)                               # 1/d = conj(d) / |d|^2
        np.multiply(d.real, tmp, out=r.real)
        np.multiply(d.imag, tmp, out=r.imag)
        np.negative(r.imag, out=r.imag)
        R[k] = r
        if not later:                                 # a zero or non-finite pivot without multipliers
            np.maximum(worst, tmp, out=tmp2)
            np.copyto(worst, np.inf, where=~np.isfinite(tmp2))
        for a in later:                               # l_ak = D_ka / d_k, and the guard max |l_ak|^2
            lk = next(slots)
            np.multiply(E[_key(E, k, a)], r, out=lk)
            L[a, k] = lk
            np.multiply(lk.real, lk.real, out=tmp)
            np.multiply(lk.imag, lk.imag, out=tmp2)
            np.add(tmp, tmp2, out=tmp)
            np.maximum(worst, tmp, out=worst)         # NaN propagates and is flagged below
        for ia, a in enumerate(later):                # D_ab -= l_ak D_kb on the upper triangle
            for bb in later[ia:]:
                ab = E[_key(E, a, bb)]
                np.multiply(L[a, k], E[_key(E, k, bb)], out=cz)
                np.subtract(ab, cz, out=ab)
            if k in y and not (isinstance(y[k], float) and y[k] == 0.0):
                ya = next(slots)                      # forward substitution y_a -= l_ak y_k
                np.multiply(L[a, k], y[k], out=ya)
                np.subtract(y[a], ya, out=ya)
                y[a] = ya
    Zc = {}
    for k, later in reversed(plan.steps):             # Z_k = y_k / d_k - sum_a l_ak Z_a
        z = z_out[:, k]
        yk = y.get(k, 0.0)
        if isinstance(yk, float) and yk == 0.0:
            z[...] = 0.0
        else:
            np.multiply(R[k], yk, out=z)
        for a in later:
            np.multiply(L[a, k], Zc[a], out=cz)
            np.subtract(z, cz, out=z)
        Zc[k] = z
    return ~(worst <= g2)


def _key(E, i, j):
    """The stored orientation of entry (i, j) of the symmetric reduced matrix."""
    return (i, j) if (i, j) in E else (j, i)


def _fallback(m, C, K, omega, force, batch, idx):
    """``np.linalg.solve`` (partial pivoting) for the flat batch indices ``idx``: (len(idx), n)."""
    n = m.shape[-1]
    multi = np.unravel_index(idx, batch)

    def pick(x, tail):
        return np.broadcast_to(x, batch + tail)[multi]

    w = pick(omega, ())[:, None, None]
    D = pick(K, (n, n)) - w**2 * (pick(m, (n,))[:, :, None] * np.eye(n)) + 1j * w * pick(C, (n, n))
    return np.linalg.solve(D, pick(force, (n,)).astype(complex)[..., None])[..., 0]
