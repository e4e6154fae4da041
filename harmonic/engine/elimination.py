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
element with a multiplier whose real or imaginary part exceeds :data:`GROWTH`,
or with a zero, overflowing or non-finite pivot (e.g. an undamped system exactly
at a resonance), is flagged and solved again by ``np.linalg.solve`` (LU with
partial pivoting). One reduction per chunk decides the common, unflagged case. With damping on every
path to the ground (``C`` positive definite), ``-iD`` has a positive definite
Hermitian part ``wC``: no pivot can vanish (Schur complements keep it), and the
flag is raised rarely, if ever, for physical models (never for the catalog
models from 0.1 Hz to 10 kHz; for their undamped versions about 1 % of the
frequencies, those near the resonances).

Chunks and threads
------------------
The batch is processed in chunks of :func:`chunk_size` elements (the work
arrays of one chunk in about 2 MB), so memory beyond the output is bounded
(about 10 MB for 10^6 frequencies x 5 variants). Chunks may be spread over
threads (``threads=`` or ``HARMONIC_NUM_THREADS``); one thread is the default.
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from ..errors import HarmonicError

__all__ = ["GROWTH", "CHUNK", "CACHE", "SMALL_BATCH", "chunk_size", "EliminationPlan", "make_plan", "solve_symmetric", "as_batch", "plan_for",
           "default_threads", "usable_cores"]

#: Largest real or imaginary part of a multiplier ``l_ik`` accepted without falling back to
#: partial pivoting (so ``|l_ik| <= sqrt(2) * GROWTH``).
GROWTH = 16.0

#: Below this many batch elements the elimination's fixed cost (~100 us of numpy calls)
#: exceeds LAPACK's; :func:`harmonic.engine.steady.displacement` then uses ``np.linalg.solve``.
SMALL_BATCH = 512

#: Largest batch chunk; the default chunk keeps the work arrays of one chunk within
#: :data:`CACHE` bytes (8192 for the paper's 4-point models, at least 1024).
CHUNK = 8192

#: Bytes of work arrays per chunk the default chunk size aims at (about an L2 cache).
CACHE = 2 * 2**20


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


@lru_cache(maxsize=256)
def _cached_plan(n: int, pattern: bytes, rhs: bytes) -> EliminationPlan:
    """:func:`make_plan` memoised on the patterns (bytes of the bool arrays (n, n) and (n,))."""
    unpack = lambda b, k: np.frombuffer(b, dtype=bool)[:k]  # noqa: E731
    return make_plan(unpack(pattern, n * n).reshape(n, n), unpack(rhs, n))


def plan_for(K, C, force) -> EliminationPlan:
    """The (memoised) plan of the structural non-zeros of ``K``, ``C`` (..., n, n) and ``force`` (..., n).

    Examples
    --------
    >>> K = np.array([[2.0, -1.0], [-1.0, 1.0]])
    >>> plan_for(K, 0.1 * K, [0.0, 1.0]).order
    (0, 1)
    """
    K, C, force = (np.asarray(x, dtype=float) for x in (K, C, force))
    nz = _nonzero(K, 2) | _nonzero(C, 2)
    nz = nz | nz.T
    return _cached_plan(nz.shape[-1], nz.tobytes(), np.ascontiguousarray(_nonzero(force, 1)).tobytes())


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
                    chunk: int | None = None, growth: float = GROWTH, threads: int | None = None,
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
    out : ndarray, shape (size, n), complex, or False, optional, keyword-only
        Output for the flattened batch (``size`` = product of the batch shape);
        may be a strided view (e.g. a slice of a larger array). ``False``: each
        chunk is solved into a scratch block that only ``on_chunk`` sees (the
        caller stores what it needs; nothing of full size is allocated), and
        None is returned.
    chunk : int, keyword-only
        Batch elements per step (default: :func:`chunk_size` of the plan; memory is
        bounded by the work arrays of one chunk per thread).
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
        powers in the same pass, :func:`harmonic.engine.steady.steady_response`).

    Returns
    -------
    Z : ndarray, shape (..., n), complex
        Displacement amplitudes [m]. Symmetry is assumed, not checked (see
        :func:`harmonic.engine.steady.displacement`, which checks it).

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
        plan = plan_for(K, C, force)
    src = _sources(plan, m, C, K, omega, force, batch)
    keep = out is not False
    if out is None:
        out = np.empty((size, n), dtype=complex)
    chunk = chunk_size(plan) if chunk is None else max(int(chunk), 1)
    spans = src.spans(size, chunk)
    nthreads = min(default_threads() if threads is None else max(int(threads), 1), len(spans) // 2 or 1)

    def work(part):
        ws = _workspace(plan, max(hi - lo for lo, hi in part))
        ws.load(src)
        for lo, hi in part:
            zb = out[lo:hi] if keep else ws.Z[:hi - lo]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):   # the guard catches these
                flag = _eliminate(plan, src, lo, hi, ws, zb, growth)
            if flag.any():
                idx = np.flatnonzero(flag)
                zb[idx] = _fallback(m, C, K, omega, force, batch, lo + idx)
            if on_chunk is not None:
                on_chunk(lo, hi, src.w_of(lo, hi), zb)

    starts = spans
    if nthreads == 1:
        work(starts)
    else:
        with ThreadPoolExecutor(nthreads) as pool:
            list(pool.map(work, [starts[t::nthreads] for t in range(nthreads)]))
    return out.reshape(batch + (n,)) if keep else None


def _grouped(m, C, K, omega, force, batch) -> bool:
    """G models (parameter sets) x F frequencies: m (G, 1, n), C, K (G, 1, n, n), omega (F,), force (n,) or (G, 1, n)."""
    return (m.ndim == 3 and m.shape[1] == 1 and C.ndim == K.ndim == 4 and C.shape[:2] == K.shape[:2] == m.shape[:2]
            and omega.ndim == 1 and batch == (m.shape[0], omega.size)
            and (force.ndim == 1 or (force.ndim == 3 and force.shape[:2] == m.shape[:2])))


def _sources(plan: EliminationPlan, m, C, K, omega, force, batch) -> "_Sources":
    """The per-entry sources of a problem (Python floats where constant over the batch)."""
    n = m.shape[-1]
    if _grouped(m, C, K, omega, force, batch):          # per-model columns (G,), frequencies (F,)
        keys = list(plan.stored)
        idx = tuple(zip(*keys))
        kv, cv = K[:, 0][(slice(None), *idx)].T, C[:, 0][(slice(None), *idx)].T   # (entries, G)
        fv = force if force.ndim == 1 else force[:, 0].T                           # (n,) or (n, G)
        return _Sources(k=dict(zip(keys, kv)), c=dict(zip(keys, cv)), m=list(m[:, 0].T),
                        f={i: float(fv[i]) if fv.ndim == 1 else fv[i] for i in plan.rhs},
                        w=np.ascontiguousarray(omega), groups=m.shape[0])
    if m.ndim == 1 and C.ndim == K.ndim == 2 and force.ndim == 1:      # one model: floats, no array views
        keys = list(plan.stored)
        kv, cv, mv = K[tuple(zip(*keys))].tolist(), C[tuple(zip(*keys))].tolist(), m.tolist()
        fv = force.tolist()
        return _Sources(k=dict(zip(keys, kv)), c=dict(zip(keys, cv)), m=mv, f={i: fv[i] for i in plan.rhs},
                        w=_entry_source(omega, batch))
    return _Sources(
        k={key: _entry_source(K[..., key[0], key[1]], batch) for key in plan.stored},
        c={key: _entry_source(C[..., key[0], key[1]], batch) for key in plan.stored},
        m=[_entry_source(m[..., i], batch) for i in range(n)],
        f={i: _entry_source(force[..., i], batch) for i in plan.rhs},
        w=_entry_source(omega, batch),
    )


def chunk_size(plan: EliminationPlan) -> int:
    """Default chunk: the work arrays of one chunk in about :data:`CACHE` bytes, 1024..:data:`CHUNK`.

    Examples
    --------
    >>> chain = np.eye(4, dtype=bool) | np.eye(4, k=1, dtype=bool) | np.eye(4, k=-1, dtype=bool)
    >>> chunk_size(make_plan(chain, [False, False, False, True]))
    7168
    >>> chunk_size(make_plan(np.ones((10, 10), dtype=bool), [True] + [False] * 9))
    1024
    """
    rows = len(plan.stored) + 2 * sum(len(t) for _, t in plan.steps) + len(plan.order) + 1   # complex rows
    return int(min(CHUNK, max(1024, CACHE // (16 * rows) // 512 * 512)))


def as_batch(m, C, K, omega, force):
    """The inputs as float arrays and their broadcast batch shape.

    Returns ``(m, C, K, omega, force, batch)`` with shapes (..., n), (..., n, n),
    (..., n, n), (...), (..., n) as given and ``batch`` the broadcast of the leading axes.

    Examples
    --------
    >>> as_batch(np.ones((3, 1, 2)), np.eye(2), np.eye(2), np.ones(5), [1.0, 0.0])[-1]
    (3, 5)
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
    return usable_cores()


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity), at least 1.

    Examples
    --------
    >>> usable_cores() >= 1
    True
    """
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
    """Per-entry batch sources (float or flat array) of K, C, m, f and w.

    ``groups = G > 0``: G models of one pattern over the same F frequencies
    (lane ``g F + f``); then ``k``, ``c``, ``m`` hold (G,) columns, ``f`` floats or
    (G,) columns and ``w`` the (F,) frequencies, and every chunk covers either
    whole models or a part of one model (:meth:`spans`), so that the assembly
    stays a few block operations.
    """

    k: dict
    c: dict
    m: list
    f: dict
    w: object
    groups: int = 0

    @cached_property
    def constant(self) -> bool:
        """True when only the frequency varies over the batch (one model)."""
        return self.groups == 0 and all(isinstance(x, float) for x in (*self.k.values(), *self.c.values(), *self.m))

    def spans(self, size: int, chunk: int) -> list:
        """The chunks ``(lo, hi)`` of the flat batch."""
        if not self.groups:
            return [(lo, min(lo + chunk, size)) for lo in range(0, size, chunk)]
        F = self.w.size
        if F <= chunk:
            step = (chunk // F) * F
            return [(lo, min(lo + step, size)) for lo in range(0, size, step)]
        return [(g * F + lo, g * F + min(lo + chunk, F)) for g in range(self.groups) for lo in range(0, F, chunk)]

    def w_of(self, lo: int, hi: int):
        """The frequencies [rad/s] of the lanes ``lo:hi`` (b,) (or a float)."""
        if not self.groups:
            return _take(self.w, lo, hi)
        F = self.w.size
        g0, f0 = divmod(lo, F)
        if f0 or hi - lo <= F:
            return self.w[f0:f0 + hi - lo]
        return np.tile(self.w, (hi - lo) // F)

    def f_of(self, i: int, lo: int, hi: int):
        """The force on point ``i`` for the lanes ``lo:hi``: a float or (b,)."""
        x = self.f[i]
        if not self.groups or isinstance(x, float):
            return _take(x, lo, hi) if not self.groups else x
        F = self.w.size
        g0, f0 = divmod(lo, F)
        if f0 or hi - lo <= F:
            return float(x[g0])
        return np.repeat(x[g0:g0 + (hi - lo) // F], F)


_LOCAL = threading.local()

#: Workspaces kept per thread (each about :data:`CACHE` bytes): reused by later calls, so a
#: small sweep does not page-fault fresh work memory in each time.
KEEP = 4


def _workspace(plan: EliminationPlan, b: int) -> "_Workspace":
    """A cached :class:`_Workspace` of this thread for ``plan`` and at least ``b`` batch elements."""
    cache = getattr(_LOCAL, "ws", None)
    if cache is None:
        cache = _LOCAL.ws = OrderedDict()
    key = (plan, b)
    ws = cache.pop(key, None)
    if ws is None:
        ws = _Workspace(plan, b)
    cache[key] = ws
    while len(cache) > KEEP:
        cache.popitem(last=False)
    return ws


class _Workspace:
    """Preallocated work blocks for one thread (rows of ``b`` batch elements): no allocation per chunk."""

    def __init__(self, plan: EliminationPlan, b: int):
        n = len(plan.order)
        self.n = n
        self.off = sorted(key for key in plan.stored if key[0] != key[1])
        self.row = {(i, i): i for i in range(n)} | {key: n + r for r, key in enumerate(self.off)}
        self.nmult = sum(len(t) for _, t in plan.steps)
        self.E = np.empty((len(self.row), b), dtype=complex)      # entries of the reduced matrices
        self.L = np.empty((max(self.nmult, 1), b), dtype=complex)  # multipliers l_ak
        self.R = np.empty((n, b), dtype=complex)                  # 1 / d_k
        self.Y = np.empty((max(self.nmult, 1), b), dtype=complex)  # y = L^{-1} f, one row per update
        self.P = np.empty((n, b))                                  # |d_k|^2
        self.Q = np.empty((n, b))                                  # 1 / |d_k|^2
        self.A = np.empty((max(self.nmult, 1), 2 * b))             # |Re l|, |Im l|
        self.w2, self.tmp, self.worst = np.empty((3, b))
        self.mx = np.empty(2 * b)
        self.cz = np.empty(b, dtype=complex)
        self.Z = np.empty((b, n), dtype=complex)                   # the chunk's solution (out=False)

    def load(self, src: _Sources) -> None:
        """Set the (rows, 1) columns of a one-model problem (or (rows, G) of a group) for the block assembly."""
        if src.groups:
            n = self.n
            self.kd = np.array([src.k[i, i] for i in range(n)])
            self.cd = np.array([src.c[i, i] for i in range(n)])
            self.md = np.array(src.m)
            G = src.groups
            self.ko = np.array([src.k[key] for key in self.off]).reshape(len(self.off), G)
            self.co = np.array([src.c[key] for key in self.off]).reshape(len(self.off), G)
        elif src.constant:
            n = self.n
            col = lambda v: np.array(v, dtype=float).reshape(-1, 1)  # noqa: E731
            self.kd, self.md = col([src.k[i, i] for i in range(n)]), col(src.m)
            self.cd = col([src.c[i, i] for i in range(n)])
            self.ko, self.co = col([src.k[key] for key in self.off]), col([src.c[key] for key in self.off])


def _assemble(src: _Sources, ws: _Workspace, lo: int, hi: int, w, w2):
    """Rows of ``ws.E``: ``D_ij = K_ij - w^2 m_i delta_ij + i w C_ij`` for the chunk (eq. 3.1, 3.2)."""
    b, n = hi - lo, ws.n
    if src.groups:                                                 # five block operations over (rows, g, f)
        F = src.w.size
        g0, f0 = divmod(lo, F)
        g = 1 if f0 or b <= F else b // F
        c = slice(g0, g0 + g)
        Ed, Eo, T = ws.E[:n, :b], ws.E[n:, :b], ws.P[:, :b]
        shape = (n, g, b // g)
        Ed3, T3, Eo3 = Ed.reshape(shape), T.reshape(shape), Eo.reshape((Eo.shape[0], g, b // g))
        w3, w23 = w[:b // g], w2[:b // g]
        np.multiply(ws.md[:, c, None], w23, out=T3)
        np.subtract(ws.kd[:, c, None], T3, out=Ed3.real)
        np.multiply(ws.cd[:, c, None], w3, out=Ed3.imag)
        Eo3.real[...] = ws.ko[:, c, None]
        np.multiply(ws.co[:, c, None], w3, out=Eo3.imag)
        return
    if src.constant:                                               # five block operations
        Ed, Eo, T = ws.E[:n, :b], ws.E[n:, :b], ws.P[:, :b]
        np.multiply(ws.md, w2, out=T)
        np.subtract(ws.kd, T, out=Ed.real)
        np.multiply(ws.cd, w, out=Ed.imag)
        Eo.real[...] = ws.ko
        np.multiply(ws.co, w, out=Eo.imag)
        return
    tmp = ws.tmp[:b]
    for key, r in ws.row.items():                                  # batched parameters: entry by entry
        e = ws.E[r, :b]
        kij, cij = _take(src.k[key], lo, hi), _take(src.c[key], lo, hi)
        if key[0] == key[1]:
            np.multiply(w2, _take(src.m[key[0]], lo, hi), out=tmp)
            np.subtract(kij, tmp, out=e.real)
        else:
            e.real[...] = kij
        np.multiply(w, cij, out=e.imag)


def _eliminate(plan: EliminationPlan, src: _Sources, lo: int, hi: int, ws: _Workspace, z_out, growth: float):
    """One chunk: assemble the entries, factorise ``L diag(d) L^T``, substitute into ``z_out`` (b, n).

    Returns the (b,) bool flags of the elements to re-solve with pivoting: a
    multiplier with a real or imaginary part above ``growth``, or a zero,
    overflowing or non-finite pivot.
    """
    b = hi - lo
    w = np.broadcast_to(src.w_of(lo, hi), (b,))
    w2, tmp, worst, cz = ws.w2[:b], ws.tmp[:b], ws.worst[:b], ws.cz[:b]
    np.multiply(w, w, out=w2)
    _assemble(src, ws, lo, hi, w, w2)
    E = {key: ws.E[r, :b] for key, r in ws.row.items()}
    y = {i: src.f_of(i, lo, hi) for i in plan.rhs}
    M, R = {}, {}
    nl = ny = 0
    for k, later in plan.steps:
        d, p, q = E[k, k], ws.P[k, :b], ws.Q[k, :b]
        np.multiply(d.real, d.real, out=p)
        np.multiply(d.imag, d.imag, out=tmp)
        np.add(p, tmp, out=p)                         # |d|^2
        np.divide(-1.0, p, out=q)                     # -1/|d|^2
        r = ws.R[k, :b]                               # -1/d = -conj(d) / |d|^2
        np.multiply(d.real, q, out=r.real)
        np.divide(d.imag, p, out=r.imag)
        R[k] = r
        for a in later:                               # negated multipliers m_ak = -l_ak = -D_ka / d_k
            mk = ws.L[nl, :b]
            nl += 1
            np.multiply(E[_key(E, k, a)], r, out=mk)
            M[a, k] = mk
        for ia, a in enumerate(later):                # D_ab += m_ak D_kb on the upper triangle
            for bb in later[ia:]:
                ab = E[_key(E, a, bb)]
                np.multiply(M[a, k], E[_key(E, k, bb)], out=cz)
                np.add(ab, cz, out=ab)
            if k in y and not (isinstance(y[k], float) and y[k] == 0.0):
                ya = ws.Y[ny, :b]                     # forward substitution y_a += m_ak y_k
                ny += 1
                np.multiply(M[a, k], y[k], out=ya)
                np.add(y[a], ya, out=ya)
                y[a] = ya
    Zc = {}
    for k, later in reversed(plan.steps):             # Z_k = y_k / d_k + sum_a m_ak Z_a
        z = z_out[:, k]
        yk = y.get(k, 0.0)
        terms = [(M[a, k], Zc[a]) for a in later]
        if not (isinstance(yk, float) and yk == 0.0):
            np.multiply(R[k], np.negative(yk) if isinstance(yk, float) else -yk, out=z)
        elif terms:
            np.multiply(*terms.pop(0), out=z)
        else:
            z[...] = 0.0
        for mk, za in terms:
            np.multiply(mk, za, out=cz)
            np.add(z, cz, out=z)
        Zc[k] = z
    return _guard(ws, b, nl, growth)


def _guard(ws: _Workspace, b: int, nl: int, growth: float):
    """Flags (b,) of the chunk's elements to re-solve with pivoting.

    A multiplier with a real or imaginary part above ``growth``, or a zero,
    overflowing or non-finite pivot: ``-1/|d|^2`` is then ``-inf``, ``-0`` or NaN
    rather than finite and negative (NaN fails every comparison). Two reductions
    over the chunk decide the common case; per-element flags are computed only
    when they fail.
    """
    Q = ws.Q[:, :b]
    Lf = ws.L[:nl, :b].view(float)
    ok = bool(np.max(Q) < 0.0) and bool(np.min(Q) > -np.inf)
    ok = ok and (nl == 0 or bool(max(np.max(Lf), -np.min(Lf)) <= growth))
    if ok:
        return np.zeros(b, dtype=bool)
    worst = ws.worst[:b]
    flag = ~np.all((Q < 0.0) & (Q > -np.inf), axis=0)
    if nl:
        A, mx = ws.A[:nl, :2 * b], ws.mx[:2 * b]
        np.abs(Lf, out=A)
        np.max(A, axis=0, out=mx)
        np.maximum(mx[0::2], mx[1::2], out=worst)
        flag |= ~(worst <= growth)
    return flag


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
