"""Compiled steady-state kernel: solve, powers, total and share in one pass (numba).

The same arithmetic as :func:`harmonic.engine.elimination.solve_symmetric` followed by
the closed forms of :func:`harmonic.engine.products.steady_powers` and
:func:`harmonic.engine.products.total_and_share`, fused into one compiled loop so that
nothing but the results ever leaves the cache:

1. assemble ``D = K - w^2 diag(m) + i w C`` (eq. 3.1, 3.2) for a block of
   :data:`BLOCK` frequencies, one row of real and one of imaginary parts per
   stored entry of the elimination plan (structure of arrays, so every inner
   loop is a unit-stride loop over the block that the compiler vectorises);
2. factorise ``D = L diag(d) L^T`` without interchanges in the plan's order
   (pivot reciprocal ``-1/d = -conj(d) / |d|^2``, negated multipliers
   ``m_ak = -D_ka / d_k``, Schur updates ``D_ab += m_ak D_kb``), the drive point
   last so that ``y = f`` (see :mod:`harmonic.engine.elimination` for the derivation);
3. back substitution ``Z_k = y_k / d_k + sum_a m_ak Z_a``;
4. ``P_E = K_jj w |Z_j|^2 / sqrt 8``, ``P_L = sqrt 3 C_jj w^2 |Z_j|^2 / sqrt 8``,
   ``P_I = m_j w^3 |Z_j|^2 / sqrt 8`` (eq. 4.2-4.7 in steady state, derived in
   :mod:`harmonic.engine.products`), the total over the points and the shares (eq. 4.9).

The guard is the one of :mod:`harmonic.engine.elimination`: a frequency whose pivot is
zero, overflowing or not finite, or whose multiplier has a real or imaginary
part above ``growth``, is flagged, and :func:`steady_response` solves it again
with ``np.linalg.solve`` (partial pivoting).

The kernel releases the GIL; a sweep is split into contiguous frequency ranges
over :func:`threads` threads (the usable cores, or ``HARMONIC_NUM_THREADS``);
every frequency is computed the same way whatever the split, so the results
are identical bit for bit.

numba is imported on the first call only (``import harmonic`` stays light);
the compiled code is cached on disk (``cache=True``), so later processes load
it instead of compiling (about 2 s the first time). :func:`available` says
whether the kernel can be used; ``HARMONIC_ENGINE=numpy`` switches it off.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import HarmonicError
from .elimination import EliminationPlan, default_threads, usable_cores

__all__ = ["BLOCK", "MIN_FREQUENCIES", "MAX_THREADS", "available", "use_compiled", "threads", "plan_arrays", "Job", "prepare",
           "run", "steady_response_compiled"]

#: Frequencies per block of the compiled loop (the work rows of one block stay in L2).
BLOCK = 512

#: Below this many frequencies per model the numpy kernel is used (in a fresh process
#: importing numba and loading the cached kernel costs ~0.4 s, the numpy kernel
#: ~80 ns per frequency and variant).
MIN_FREQUENCIES = 50_000

#: Default upper bound of :func:`threads` (measured on 2 cores only; more threads
#: than that mostly wait for memory).
MAX_THREADS = 4

_RSQRT8 = 1.0 / np.sqrt(8.0)


def _engine() -> str:
    engine = os.environ.get("HARMONIC_ENGINE", "auto").strip().lower() or "auto"
    if engine not in ("auto", "numpy", "numba"):
        raise HarmonicError(f"HARMONIC_ENGINE must be 'auto', 'numpy' or 'numba', got {engine!r}")
    return engine


@lru_cache(maxsize=1)
def _numba_importable() -> bool:
    try:
        import numba  # noqa: F401
    except Exception:   # not installed, or broken against this numpy
        return False
    return True


def available() -> bool:
    """True if the compiled kernel can be used (numba installed, not switched off).

    Checks that numba is installed without importing it (``importlib.util.find_spec``;
    the import takes about 0.4 s). Once numba has been imported (the kernel's first
    call, or :func:`use_compiled`), it is also true only if that import worked.

    Examples
    --------
    >>> isinstance(available(), bool)
    True
    """
    if _engine() == "numpy":
        return False
    if _numba_importable.cache_info().currsize:     # the import was tried: its outcome
        return _numba_importable()
    import importlib.util

    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):     # a broken or half-installed package
        return False


def use_compiled(frequencies: int) -> bool:
    """Whether a steady sweep of ``frequencies`` frequencies of one model uses this kernel.

    ``HARMONIC_ENGINE=numba``: always (if numba is importable); ``numpy``: never;
    ``auto`` (default): from :data:`MIN_FREQUENCIES` frequencies on.

    Examples
    --------
    >>> use_compiled(10)
    False
    """
    engine = _engine()
    if engine == "numpy" or not _numba_importable():
        return False
    return engine == "numba" or frequencies >= MIN_FREQUENCIES


def plan_arrays(plan: EliminationPlan, m, C, K):
    """The plan and the model as flat arrays for the compiled loop.

    Parameters
    ----------
    plan : EliminationPlan
        With exactly one forced point, eliminated last.
    m : array_like, shape (n,)
        Mass diagonal [kg] (tool mass included).
    C, K : array_like, shape (n, n)
        Symmetric damping [N s/m] and stiffness [N/m] matrices.

    Returns
    -------
    ek, ec, em : ndarray, shape (E,)
        ``K``, ``C`` and ``m`` (diagonal rows only) of each stored entry; rows
        ``0..n-1`` are the diagonal ``(i, i)``.
    pivots : ndarray of int, shape (n,)
        Pivot points in elimination order.
    mult : ndarray of int, shape (L, 2)
        ``(multiplier row, entry row D_ka)``; the pivot is the step's.
    update : ndarray of int, shape (U, 3)
        ``(entry row D_ab, multiplier row m_ak, entry row D_kb)``.
    back : ndarray of int, shape (L, 3)
        ``(point k, multiplier row m_ak, point a)`` in substitution order.
    mrange, urange : ndarray of int, shape (n, 2)
        Rows of ``mult`` and ``update`` belonging to each step.

    Examples
    --------
    >>> from harmonic.engine.elimination import make_plan
    >>> chain = np.eye(3, dtype=bool) | np.eye(3, k=1, dtype=bool) | np.eye(3, k=-1, dtype=bool)
    >>> K = np.array([[2.0, -1, 0], [-1, 2, -1], [0, -1, 1]])
    >>> arrays = plan_arrays(make_plan(chain, [False, False, True]), np.ones(3), 0.1 * K, K)
    >>> arrays[3].tolist(), arrays[4].tolist()
    ([0, 1, 2], [[0, 3], [1, 4]])
    """
    n = len(plan.order)
    off = sorted(key for key in plan.stored if key[0] != key[1])
    row = {(i, i): i for i in range(n)} | {key: n + r for r, key in enumerate(off)}

    def at(i, j):
        return row[(i, j)] if (i, j) in row else row[(j, i)]

    keys = sorted(row, key=row.get)
    m, C, K = (np.asarray(x, dtype=float) for x in (m, C, K))
    ek = np.array([K[i, j] for i, j in keys])
    ec = np.array([C[i, j] for i, j in keys])
    em = np.array([m[i] if i == j else 0.0 for i, j in keys])
    mult, update, back, mrange, urange, index = [], [], [], [], [], {}
    for k, later in plan.steps:
        m0, u0 = len(mult), len(update)
        for a in later:
            index[a, k] = len(mult)
            mult.append((len(mult), at(k, a)))
        for ia, a in enumerate(later):
            for b in later[ia:]:
                update.append((at(a, b), index[a, k], at(k, b)))
        mrange.append((m0, len(mult)))
        urange.append((u0, len(update)))
    for k, later in reversed(plan.steps):
        back.extend((k, index[a, k], a) for a in later)

    def ints(x, width):
        return np.array(x, dtype=np.int64).reshape(-1, width)

    return (ek, ec, em, np.array(plan.order, dtype=np.int64), ints(mult, 2), ints(update, 3), ints(back, 3),
            ints(mrange, 2), ints(urange, 2))


def _steady_block_loop(ek, ec, em, pivots, mult, update, back, mrange, urange, kd, cd, md, drive, f0, omega,
                       Zo, Io, Lo, Eo, So, To, flag, growth, block, start, stop):
    """The compiled loop over the frequencies ``start:stop`` (see the module docstring); jitted by :func:`_kernel`.

    Shapes: ``omega`` (F,); ``Zo`` (n, F) complex; ``Io``, ``Lo``, ``Eo``, ``So``
    (n, F); ``To`` (F,); ``flag`` (F,) bool; ``kd``, ``cd``, ``md`` (n,) the
    diagonals ``K_jj``, ``sqrt 3 C_jj``, ``m_j``. Only columns ``start:stop``
    are read and written, so disjoint ranges can run on different threads.
    """
    nE = ek.size
    n = kd.size
    nM = max(mult.shape[0], 1)
    B = block
    Er = np.empty((nE, B))
    Ei = np.empty((nE, B))
    Mr = np.empty((nM, B))
    Mi = np.empty((nM, B))
    Rr = np.empty((n, B))
    Ri = np.empty((n, B))
    Zr = np.empty((n, B))
    Zi = np.empty((n, B))
    qmax = np.empty(B)
    bad = np.empty(B)
    grow = np.empty(B)
    u1 = np.empty(B)
    u2 = np.empty(B)
    u3 = np.empty(B)
    tot = np.empty(B)
    for c0 in range(start, stop, B):
        b = min(B, stop - c0)
        om = omega[c0:c0 + b]
        for r in range(nE):                              # D = K - w^2 M + i w C (eq. 3.1, 3.2)
            kk, cc, mm = ek[r], ec[r], em[r]
            er, ei = Er[r], Ei[r]
            for l in range(b):
                w = om[l]
                er[l] = kk - w * w * mm
                ei[l] = cc * w
        for l in range(b):
            qmax[l] = -np.inf
            bad[l] = 0.0
            grow[l] = 0.0
        for s in range(pivots.size):                     # D = L diag(d) L^T
            k = pivots[s]
            dr_, di_, rr_, ri_ = Er[k], Ei[k], Rr[k], Ri[k]
            for l in range(b):
                dr, di = dr_[l], di_[l]
                q = -1.0 / (dr * dr + di * di)           # -1/|d|^2
                rr_[l] = dr * q                          # -1/d = -conj(d)/|d|^2
                ri_[l] = -di * q
                qmax[l] = max(qmax[l], q)
                bad[l] += q - q                          # NaN if q is not finite
            for t in range(mrange[s, 0], mrange[s, 1]):  # m_ak = -D_ka / d_k
                xr_, xi_ = Er[mult[t, 1]], Ei[mult[t, 1]]
                mr_, mi_ = Mr[mult[t, 0]], Mi[mult[t, 0]]
                for l in range(b):
                    xr, xi, rr, ri = xr_[l], xi_[l], rr_[l], ri_[l]
                    yr = xr * rr - xi * ri
                    yi = xr * ri + xi * rr
                    mr_[l] = yr
                    mi_[l] = yi
                    grow[l] = max(grow[l], max(abs(yr), abs(yi)))
                    bad[l] += (yr - yr) + (yi - yi)
            for t in range(urange[s, 0], urange[s, 1]):  # D_ab += m_ak D_kb
                dr_, di_ = Er[update[t, 0]], Ei[update[t, 0]]
                ar_, ai_ = Mr[update[t, 1]], Mi[update[t, 1]]
                xr_, xi_ = Er[update[t, 2]], Ei[update[t, 2]]
                for l in range(b):
                    ar, ai, xr, xi = ar_[l], ai_[l], xr_[l], xi_[l]
                    dr_[l] += ar * xr - ai * xi
                    di_[l] += ar * xi + ai * xr
        for j in range(n):                               # points not coupled to the drive stay at 0
            zr_, zi_ = Zr[j], Zi[j]
            for l in range(b):
                zr_[l] = 0.0
                zi_[l] = 0.0
        zr_, zi_, rr_, ri_ = Zr[drive], Zi[drive], Rr[drive], Ri[drive]
        for l in range(b):                               # Z_drive = f0 / d
            zr_[l] = -f0 * rr_[l]
            zi_[l] = -f0 * ri_[l]
        for t in range(back.shape[0]):                   # Z_k = sum_a m_ak Z_a
            zr_, zi_ = Zr[back[t, 0]], Zi[back[t, 0]]
            ar_, ai_ = Mr[back[t, 1]], Mi[back[t, 1]]
            xr_, xi_ = Zr[back[t, 2]], Zi[back[t, 2]]
            for l in range(b):
                ar, ai, xr, xi = ar_[l], ai_[l], xr_[l], xi_[l]
                zr_[l] += ar * xr - ai * xi
                zi_[l] += ar * xi + ai * xr
        for l in range(b):                               # w/sqrt8, w^2/sqrt8, w^3/sqrt8
            w = om[l]
            u1[l] = w * _RSQRT8
            u2[l] = u1[l] * w
            u3[l] = u2[l] * w
            tot[l] = 0.0
        for j in range(n):                               # eq. 4.2-4.7, steady state
            zr_, zi_ = Zr[j], Zi[j]
            zo, io, lo = Zo[j, c0:c0 + b], Io[j, c0:c0 + b], Lo[j, c0:c0 + b]
            eo, so = Eo[j, c0:c0 + b], So[j, c0:c0 + b]
            kj, cj, mj = kd[j], cd[j], md[j]
            for l in range(b):
                zr, zi = zr_[l], zi_[l]
                a = zr * zr + zi * zi
                pe = kj * u1[l] * a
                pl = cj * u2[l] * a
                pi = mj * u3[l] * a
                zo[l] = complex(zr, zi)
                io[l] = pi
                lo[l] = pl
                eo[l] = pe
                s_ = pi + pl + pe
                so[l] = s_
                tot[l] += s_
        to = To[c0:c0 + b]
        for l in range(b):                               # eq. 4.9
            to[l] = tot[l]
            u1[l] = 100.0 / tot[l]
        for j in range(n):
            so = So[j, c0:c0 + b]
            for l in range(b):
                so[l] *= u1[l]
        fl = flag[c0:c0 + b]
        for l in range(b):
            fl[l] = not (bad[l] == 0.0 and qmax[l] < 0.0 and grow[l] <= growth)


@lru_cache(maxsize=1)
def _kernel():
    """The jitted loop (numba imported here, on first use)."""
    import numba

    return numba.njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)(_steady_block_loop)


def threads() -> int:
    """Threads of the compiled kernel: ``HARMONIC_NUM_THREADS`` if set (``0``: all usable cores), else the
    usable cores up to :data:`MAX_THREADS`.

    The kernel releases the GIL and each thread fills its own contiguous
    stretch of frequencies, so the results do not depend on the thread count
    (bit for bit). :func:`harmonic.sweep` faults the result pages in before the
    threads start (:mod:`harmonic.pages`): threads that fault fresh pages in
    while another core computes are sometimes stalled for 100 ms and more on a
    virtual machine, threads writing mapped pages rarely are (see
    reports/performance.md). Dask workers run with ``HARMONIC_NUM_THREADS=1``
    (:data:`harmonic.parallel.WORKER_ENVIRON`): there the workers are the
    parallelism.

    Examples
    --------
    >>> threads() >= 1
    True
    """
    if os.environ.get("HARMONIC_NUM_THREADS", "").strip():
        return default_threads()
    return min(usable_cores(), MAX_THREADS)


@lru_cache(maxsize=4)
def _pool(workers: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(workers, thread_name_prefix="harmonic-kernel")


def steady_response_compiled(plan: EliminationPlan, m, C, K, omega, force: float, drive: int, out: dict,
                             *, growth: float, block: int = BLOCK, nthreads: int | None = None):
    """Fill ``out`` with the steady response of one model by the compiled loop.

    Parameters
    ----------
    plan : EliminationPlan
        Elimination plan with the drive point last and no other forced point.
    m : ndarray, shape (n,); C, K : ndarray, shape (n, n)
        Mass diagonal [kg], damping [N s/m] and stiffness [N/m] matrices.
    omega : ndarray, shape (F,)
        Angular frequencies [rad/s].
    force : float
        Force amplitude on the drive point [N].
    drive : int
        Index of the drive point.
    out : dict
        ``"displacement"`` (F, n) complex, ``"inertia"``, ``"loss"``,
        ``"elasticity"``, ``"share"`` (F, n) and ``"total"`` (F,) arrays (views
        are fine; point-major memory, ``(n, F)`` rows contiguous, is fastest).
    growth : float, keyword-only
        Multiplier bound of the guard.
    block : int, keyword-only
        Frequencies per block.
    nthreads : int, optional, keyword-only
        Threads over contiguous frequency ranges (default :func:`threads`; one
        thread below two blocks per thread). See :func:`run`.

    Returns
    -------
    flag : ndarray of bool, shape (F,)
        The frequencies to solve again with pivoting.

    Examples
    --------
    See :func:`harmonic.engine.steady.steady_response`, which calls this and
    handles the flagged frequencies.
    """
    job = prepare(plan, m, C, K, omega, force, drive, out, growth=growth, block=block)
    run([job], nthreads=nthreads)
    return job.flag


@dataclass(frozen=True)
class Job:
    """One model's arguments to the compiled loop (all but the frequency range) and its guard flags (F,)."""

    args: tuple
    flag: np.ndarray
    block: int

    @property
    def size(self) -> int:
        """Number of frequencies F."""
        return self.flag.size


def prepare(plan: EliminationPlan, m, C, K, omega, force: float, drive: int, out: dict, *, growth: float,
            block: int = BLOCK) -> Job:
    """The :class:`Job` of one model (arguments as :func:`steady_response_compiled`); nothing is computed yet."""
    arrays = plan_arrays(plan, m, C, K)
    kd = np.ascontiguousarray(np.diagonal(K), dtype=float)
    cd = np.sqrt(3.0) * np.ascontiguousarray(np.diagonal(C), dtype=float)
    md = np.ascontiguousarray(m, dtype=float)
    omega = np.ascontiguousarray(omega, dtype=float)
    block = max(int(block), 1)
    flag = np.empty(omega.size, dtype=bool)
    args = (*arrays, kd, cd, md, int(drive), float(force), omega,
            out["displacement"].T, out["inertia"].T, out["loss"].T, out["elasticity"].T, out["share"].T,
            out["total"], flag, float(growth), block)
    return Job(args, flag, block)


def run(jobs: list[Job], *, nthreads: int | None = None) -> None:
    """Run the compiled loop over all frequencies of all ``jobs``, on ``nthreads`` threads.

    The jobs' frequencies, one model after the other, are cut into ``nthreads``
    contiguous, block-aligned pieces of about equal length, one per thread. So
    each thread writes its own stretch of the output memory (a sweep's results
    are mostly fresh pages: threads working on different stretches fault
    different pages in, instead of waiting for each other's), and every
    frequency is computed the same way whatever the split.

    Examples
    --------
    See :func:`steady_response_compiled`.
    """
    kernel = _kernel()
    total = sum(job.size for job in jobs)
    block = max((job.block for job in jobs), default=BLOCK)
    nt = max(1, min(threads() if nthreads is None else int(nthreads), total // (2 * block)))
    starts = np.cumsum([0] + [job.size for job in jobs])
    bounds = [(0, 0)]                                  # (job, frequency) where each piece starts
    for t in range(1, nt):
        c = total * t // nt
        j = int(np.searchsorted(starts, c, side="right")) - 1
        bounds.append((j, (c - int(starts[j])) // jobs[j].block * jobs[j].block))
    bounds.append((len(jobs), 0))
    pieces = []
    for (j0, l0), (j1, l1) in zip(bounds[:-1], bounds[1:]):
        piece = []
        for j in range(j0, min(j1, len(jobs) - 1) + 1):
            lo, hi = (l0 if j == j0 else 0), (l1 if j == j1 else jobs[j].size)
            if hi > lo:
                piece.append((jobs[j], lo, hi))
        pieces.append(piece)

    def work(piece):
        for job, lo, hi in piece:
            kernel(*job.args, lo, hi)

    if nt == 1:
        work(pieces[0])
        return
    futures = [_pool(nt - 1).submit(work, piece) for piece in pieces[1:]]
    work(pieces[0])
    for fut in futures:
        fut.result()
