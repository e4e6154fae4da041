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

__all__ = ["BLOCK", "CACHE", "block_size", "installed", "MAX_THREADS", "available", "use_compiled", "threads", "plan_arrays", "Job", "prepare",
           "run", "steady_response_compiled", "warm"]

#: Frequencies per block of the compiled loop (the work rows of one block stay in L2).
BLOCK = 512

#: Bytes of work rows per block the default block size aims at (measured best on dense
#: 40- and 80-point models: blocks of 16 lanes cost 1.5x those of 64; an L3 slice).
CACHE = 2**23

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


@lru_cache(maxsize=1)
def installed() -> bool:
    """True if numba can be found (without importing it: the import alone takes about 0.4 s).

    Examples
    --------
    >>> isinstance(installed(), bool)
    True
    """
    import importlib.util

    return importlib.util.find_spec("numba") is not None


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


def use_compiled(frequencies: int, *, plan: EliminationPlan | None = None) -> bool:
    """Whether a steady sweep of ``frequencies`` frequencies of one model uses this kernel.

    ``HARMONIC_ENGINE=numba``: always (if numba is importable); ``numpy``: never;
    ``auto`` (default): when :func:`harmonic.engine.cost.choose` finds it the
    cheapest for ``plan`` (default: the paper's 4-point Dong model), numba's
    import and the kernel's load included while they are not done yet.

    Examples
    --------
    >>> use_compiled(10)
    False
    """
    engine = _engine()
    if engine == "numpy" or not installed():
        return False
    if engine == "numba":
        return True
    from .cost import choose

    return choose(plan or _paper_plan(), frequencies) == "compiled"


@lru_cache(maxsize=1)
def _paper_plan() -> EliminationPlan:
    """The elimination plan of the Dong et al. 4-point model (elements z1-g, z1-z2, z2-z3, z2-z4, z3-z4; drive z4)."""
    from .elimination import make_plan

    pat = np.eye(4, dtype=bool)
    for a, b in ((0, 1), (1, 2), (1, 3), (2, 3)):
        pat[a, b] = pat[b, a] = True
    return make_plan(pat, [False, False, False, True])


def plan_arrays(plan: EliminationPlan, m, C, K):
    """The plan and the model as flat arrays for the compiled loop.

    Parameters
    ----------
    plan : EliminationPlan
        With exactly one forced point, eliminated last.
    m : array_like, shape (..., n)
        Mass diagonal [kg] (tool mass included).
    C, K : array_like, shape (..., n, n)
        Symmetric damping [N s/m] and stiffness [N/m] matrices (leading axes: models of one pattern).

    Returns
    -------
    ek, ec, em : ndarray, shape (..., E)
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
    ii, jj = (np.array(x, dtype=np.int64) for x in zip(*keys))
    ek, ec = K[..., ii, jj], C[..., ii, jj]                       # (..., E): one row per model
    em = np.where(ii == jj, m[..., ii], 0.0)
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
    """The compiled loop over the lanes ``start:stop`` (see the module docstring); jitted by :func:`_kernel`.

    ``G`` models (parameter sets) of one pattern over the same ``F`` frequencies;
    lane ``l = g F + f``. Shapes: ``ek``, ``ec``, ``em`` (G, E) the entries of
    each model; ``kd``, ``cd``, ``md`` (G, n) the diagonals ``K_jj``,
    ``sqrt 3 C_jj``, ``m_j``; ``f0`` (G,) the drive force; ``omega`` (F,);
    ``Zo`` (G, n, F) complex; ``Io``, ``Lo``, ``Eo``, ``So`` (G, n, F); ``To``
    (G, F); ``flag`` (G, F) bool. Only lanes ``start:stop`` are read and
    written, so disjoint ranges can run on different threads. A block within
    one model assembles from scalars and stores unit-stride rows; a block that
    spans models (few frequencies per model, e.g. a Monte Carlo study) gathers
    per lane.
    """
    nE = ek.shape[1]
    n = kd.shape[1]
    F = omega.size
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
    om = np.empty(B)
    gl = np.empty(B, dtype=np.int64)
    fl_ = np.empty(B, dtype=np.int64)
    c0 = start
    while c0 < stop:
        b = min(B, stop - c0)
        g0 = c0 // F
        f00 = c0 - g0 * F
        if F >= B:                                       # blocks end where a model ends
            b = min(b, F - f00)
        single = f00 + b <= F                            # the block lies within model g0
        for l in range(b):
            g = (c0 + l) // F
            gl[l] = g
            fl_[l] = c0 + l - g * F
            om[l] = omega[fl_[l]]
        for r in range(nE):                              # D = K - w^2 M + i w C (eq. 3.1, 3.2)
            er, ei = Er[r], Ei[r]
            if single:
                kk, cc, mm = ek[g0, r], ec[g0, r], em[g0, r]
                for l in range(b):
                    w = om[l]
                    er[l] = kk - w * w * mm
                    ei[l] = cc * w
            else:
                for l in range(b):
                    w = om[l]
                    g = gl[l]
                    er[l] = ek[g, r] - w * w * em[g, r]
                    ei[l] = ec[g, r] * w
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
            fz = f0[gl[l]]
            zr_[l] = -fz * rr_[l]
            zi_[l] = -fz * ri_[l]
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
            if single:
                zo, io, lo = Zo[g0, j, f00:f00 + b], Io[g0, j, f00:f00 + b], Lo[g0, j, f00:f00 + b]
                eo, so = Eo[g0, j, f00:f00 + b], So[g0, j, f00:f00 + b]
                kj, cj, mj = kd[g0, j], cd[g0, j], md[g0, j]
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
            else:
                for l in range(b):
                    g, f = gl[l], fl_[l]
                    zr, zi = zr_[l], zi_[l]
                    a = zr * zr + zi * zi
                    pe = kd[g, j] * u1[l] * a
                    pl = cd[g, j] * u2[l] * a
                    pi = md[g, j] * u3[l] * a
                    Zo[g, j, f] = complex(zr, zi)
                    Io[g, j, f] = pi
                    Lo[g, j, f] = pl
                    Eo[g, j, f] = pe
                    s_ = pi + pl + pe
                    So[g, j, f] = s_
                    tot[l] += s_
        for l in range(b):                               # eq. 4.9
            To[gl[l], fl_[l]] = tot[l]
            u1[l] = 100.0 / tot[l]
            flag[gl[l], fl_[l]] = not (bad[l] == 0.0 and qmax[l] < 0.0 and grow[l] <= growth)
        for j in range(n):
            if single:
                so = So[g0, j, f00:f00 + b]
                for l in range(b):
                    so[l] *= u1[l]
            else:
                for l in range(b):
                    So[gl[l], j, fl_[l]] *= u1[l]
        c0 += b


@lru_cache(maxsize=1)
def _kernel():
    """The jitted loop (numba imported here, on first use)."""
    import numba

    from .cost import kernel_loaded

    kernel = numba.njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)(_steady_block_loop)
    kernel_loaded()                       # the choice of kernel counts no load cost from now on
    return kernel


def warm() -> None:
    """Load the kernel's machine code now: numba imported, the kernel called on zero lanes of a one-point
    model with the argument types every call uses (numba loads the code from its on-disk cache, next to this
    file or, for a read-only install, in the user's cache directory such as ``~/.cache/numba``; or compiles it
    once after an install).

    Examples
    --------
    >>> warm() if available() else None
    """
    kernel = _kernel()
    from .elimination import make_plan

    F = 16
    out = {k: np.empty((1, F), dtype=complex if k == "displacement" else float).T
           for k in ("displacement", "inertia", "loss", "elasticity", "share")} | {"total": np.empty(F)}
    job = prepare(make_plan(np.ones((1, 1), dtype=bool), [True]), np.ones(1), np.ones((1, 1)), np.ones((1, 1)),
                  np.ones(F), 1.0, 0, out, growth=16.0)
    kernel(*job.args, 0, 0)


def threads() -> int:
    """Threads of the compiled kernel: ``HARMONIC_NUM_THREADS`` if set (``0``: all usable cores), else the
    usable cores up to :data:`MAX_THREADS`.

    The kernel releases the GIL and each thread fills its own contiguous
    stretch of frequencies, so the results do not depend on the thread count
    (bit for bit). Dask workers run with ``HARMONIC_NUM_THREADS=1``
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
                             *, growth: float, block: int | None = None, nthreads: int | None = None):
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
    block : int, optional, keyword-only
        Frequencies per block (default :func:`block_size`).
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


def block_size(plan: EliminationPlan) -> int:
    """Lanes per block: the work rows of one block in about :data:`CACHE` bytes, 16..:data:`BLOCK`.

    Examples
    --------
    >>> from harmonic.engine.elimination import make_plan
    >>> chain = np.eye(4, dtype=bool) | np.eye(4, k=1, dtype=bool) | np.eye(4, k=-1, dtype=bool)
    >>> block_size(make_plan(chain, [False, False, False, True]))
    512
    >>> block_size(make_plan(np.ones((80, 80), dtype=bool), [True] + [False] * 79))
    64
    """
    n = len(plan.order)
    rows = 2 * (len(plan.stored) + sum(len(t) for _, t in plan.steps) + 2 * n) + 10   # doubles per lane
    return int(min(BLOCK, max(16, CACHE // (8 * rows) // 16 * 16)))


def prepare(plan: EliminationPlan, m, C, K, omega, force, drive: int, out: dict, *, growth: float,
            block: int | None = None) -> Job:
    """The :class:`Job` of one model or of G models of one pattern; nothing is computed yet.

    Parameters
    ----------
    plan, drive, growth : as :func:`steady_response_compiled`.
    m : array_like, shape (n,) or (G, n)
    C, K : array_like, shape (n, n) or (G, n, n)
    omega : array_like, shape (F,)
    force : float or array_like, shape (G,)
        The drive force of each model [N].
    out : dict
        As :func:`steady_response_compiled` for one model, or with a leading G
        axis: ``"displacement"`` and the powers (G, F, n), ``"total"`` (G, F).
    block : int, optional, keyword-only
        Lanes per block (default :func:`block_size`).
    """
    m, C, K = (np.asarray(x, dtype=float) for x in (m, C, K))
    one = m.ndim == 1
    m, C, K = (x[None] if one else x for x in (m, C, K))
    G = m.shape[0]
    ek, ec, em, *arrays = plan_arrays(plan, m, C, K)
    # writeable copies: one argument type whatever n (np.diagonal of a 1-point model is a read-only view)
    kd = np.array(np.diagonal(K, axis1=-2, axis2=-1), dtype=float)
    cd = np.sqrt(3.0) * np.ascontiguousarray(np.diagonal(C, axis1=-2, axis2=-1), dtype=float)
    md = np.array(m, dtype=float)
    f0 = np.array(np.broadcast_to(np.asarray(force, dtype=float), (G,)))     # writeable, C: one signature
    omega = np.ascontiguousarray(omega, dtype=float)
    block = block_size(plan) if block is None else max(int(block), 1)
    flag = np.empty((G, omega.size), dtype=bool)

    def rows(x):                                   # (F, n) -> (1, n, F); (G, F, n) -> (G, n, F)
        return x.T[None] if one else x.transpose(0, 2, 1)

    total = out["total"][None] if one else out["total"]
    args = (np.ascontiguousarray(ek), np.ascontiguousarray(ec), np.ascontiguousarray(em), *arrays,
            kd, cd, md, int(drive), f0, omega,
            rows(out["displacement"]), rows(out["inertia"]), rows(out["loss"]), rows(out["elasticity"]),
            rows(out["share"]), total, flag, float(growth), block)
    return Job(args, flag.reshape(-1) if not one else flag[0], block)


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
