"""Steady-state harmonic response: the complex displacement amplitudes.

For the sine force ``F(t) = F0 sin(wt)`` on the drive point, the periodic
response is ``z(t) = Im(Z e^{iwt})`` with

    (K - w^2 M + i w C) Z = f                                   (eq. 3.1, 3.2)

where ``f`` is the real force-amplitude vector (F0 on the drive point, 0 elsewhere).
The dynamic stiffness matrix is complex symmetric; it is solved for every batch
element at once, in chunks of bounded memory, by the elementwise elimination of
:mod:`harmonic.engine.elimination` (reference: batched ``np.linalg.solve``).
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .compiled import prepare, run, use_compiled
from .elimination import GROWTH, SMALL_BATCH, _cached_plan, _fallback, as_batch, solve_symmetric
from .products import _RSQRT8, _SQRT3, KINDS, steady_powers, total_and_share

__all__ = ["dynamic_stiffness", "displacement", "reference_displacement", "steady_response",
           "steady_response_many"]

#: Batch elements handled per chunk by :func:`reference_displacement` (bounded memory).
CHUNK = 1 << 15


def dynamic_stiffness(m, C, K, omega):
    """``D = K - w^2 diag(m) + i w C``.

    Parameters
    ----------
    m : array_like, shape (..., n)
        Diagonal of the mass matrix [kg].
    C, K : array_like, shape (..., n, n)
        Damping [N s/m] and stiffness [N/m] matrices.
    omega : array_like, shape (...)
        Angular frequency [rad/s].

    Returns
    -------
    D : ndarray, shape (..., n, n), complex [N/m]
    """
    m = np.asarray(m, dtype=float)
    w = np.asarray(omega, dtype=float)[..., None, None]
    n = m.shape[-1]
    eye = np.eye(n)
    return np.asarray(K) - w**2 * (m[..., :, None] * eye) + 1j * w * np.asarray(C)


def displacement(m, C, K, omega, force):
    """Complex displacement amplitudes ``Z`` with ``z(t) = Im(Z e^{iwt})``.

    Solves ``(K - w^2 M + i w C) Z = f`` (eq. 3.1, 3.2) for every batch element.
    Symmetric ``C`` and ``K`` (always, for assembled models) go through the
    elementwise symmetric elimination of :mod:`harmonic.engine.elimination` (chunked,
    guarded by partial pivoting where a multiplier grows); small batches
    (fewer than :data:`SMALL_BATCH` elements) and non-symmetric input through
    :func:`reference_displacement`. Both agree to about 1e-13 relative.

    Parameters
    ----------
    m : array_like, shape (..., n)
        Diagonal of the mass matrix [kg].
    C, K : array_like, shape (..., n, n)
        Damping [N s/m] and stiffness [N/m] matrices.
    omega : array_like, shape (...)
        Angular frequency [rad/s], > 0.
    force : array_like, shape (..., n)
        Force amplitude on each point [N] (F0 on the drive point).

    Returns
    -------
    Z : ndarray, shape (..., n), complex [m]
        The leading axes are the broadcast of those of the inputs.

    Examples
    --------
    One mass on a spring and damper, ``Z = F0 / (k - w^2 m + i w c)``:

    >>> Z = displacement([2.0], [[[3.0]]], [[[50.0]]], np.array([4.0]), [10.0])
    >>> np.allclose(Z[0, 0], 10.0 / (50.0 - 16.0 * 2.0 + 12.0j))
    True
    """
    m, C, K, omega, force, batch = as_batch(m, C, K, omega, force)
    if math.prod(batch) >= SMALL_BATCH and _symmetric(C) and _symmetric(K):
        return solve_symmetric(m, C, K, omega, force)
    return reference_displacement(m, C, K, omega, force)


def _symmetric(A: np.ndarray) -> bool:
    return A.ndim >= 2 and A.shape[-1] == A.shape[-2] and np.array_equal(A, np.swapaxes(A, -1, -2))


def reference_displacement(m, C, K, omega, force):
    """The same solution by batched ``np.linalg.solve`` (LAPACK LU with partial pivoting), chunked.

    The reference for :func:`displacement` (tests, benchmark) and its path for
    non-symmetric input. Shapes as in :func:`displacement`.

    Examples
    --------
    >>> Z = reference_displacement([2.0], [[[3.0]]], [[[50.0]]], np.array([4.0]), [10.0])
    >>> np.allclose(Z[0, 0], 10.0 / (50.0 - 16.0 * 2.0 + 12.0j))
    True
    """
    m, C, K, omega, force, shape = as_batch(m, C, K, omega, force)
    n = m.shape[-1]
    m, omega, force = (np.broadcast_to(m, shape + (n,)), np.broadcast_to(omega, shape),
                       np.broadcast_to(force, shape + (n,)))
    C, K = np.broadcast_to(C, shape + (n, n)), np.broadcast_to(K, shape + (n, n))
    size = int(np.prod(shape, dtype=np.int64))
    m, omega, force = m.reshape(size, n), omega.reshape(size), force.reshape(size, n)
    C, K = C.reshape(size, n, n), K.reshape(size, n, n)
    out = np.empty((size, n), dtype=complex)
    for lo in range(0, size, CHUNK):
        s = slice(lo, lo + CHUNK)
        D = dynamic_stiffness(m[s], C[s], K[s], omega[s])
        out[s] = np.linalg.solve(D, force[s][..., None].astype(complex))[..., 0]
    return out.reshape(shape + (n,))


def steady_response(m, C, K, omega, force, *, out: dict | None = None):
    """Displacement and steady-state RMS powers in one pass over the batch.

    The same numbers as ``Z = displacement(m, C, K, omega, force)`` followed by
    ``steady_powers(Z, omega, m, diag C, diag K)``, but the powers of each chunk
    are computed while its ``Z`` is still in cache (formulas of
    :func:`steady_powers`), into caller-provided arrays if given: no full-size
    temporaries. Optionally also the total over the points and the shares
    (eq. 4.9), as :func:`harmonic.sweep` defines them.

    Parameters
    ----------
    m : array_like, shape (n,)
        Diagonal of the mass matrix [kg] (one model; batched parameters go
        through :func:`harmonic.engine.steady.displacement` and :func:`steady_powers`).
    C, K : array_like, shape (n, n)
        Symmetric damping [N s/m] and stiffness [N/m] matrices.
    omega : array_like, shape (F,)
        Angular frequency [rad/s].
    force : array_like, shape (n,)
        Force amplitudes [N].
    out : dict, optional, keyword-only
        Arrays to fill: ``"displacement"`` (F, n) complex, any of :data:`KINDS`
        (F, n), and optionally ``"total"`` (F,), the sum of the three powers over
        the points [W], and ``"share"`` (F, n), ``100 * (P_I + P_L + P_E) / total``
        [%]; views into larger arrays are fine. Missing ones are allocated
        (``total`` and ``share`` only when asked for).

    Returns
    -------
    Z : ndarray, shape (F, n), complex
        Displacement amplitudes [m].
    powers : dict of str to ndarray, shape (F, n)
        RMS power of inertia, loss and elasticity [W] (and ``total``, ``share``
        when given in ``out``).

    Examples
    --------
    >>> m, C, K = np.array([2.0]), np.array([[4.0]]), np.array([[800.0]])
    >>> w = np.array([10.0, 20.0, 30.0])
    >>> Z, p = steady_response(m, C, K, w, [1.0], out={"total": None, "share": None})
    >>> q = steady_powers(displacement(m, C, K, w, [1.0]), w, m, [4.0], [800.0])
    >>> all(np.allclose(p[k], q[k], rtol=1e-14, atol=0) for k in KINDS)
    True
    >>> p["share"][:, 0]
    array([100., 100., 100.])
    """
    m, C, K, omega, force = (np.asarray(x, dtype=float) for x in (m, C, K, omega, force))
    F, n = omega.size, m.shape[-1]
    out = dict(out or {})
    if not _one_model(m, C, K, omega, force):
        Z = displacement(m, C, K, omega, force)
        p = steady_powers(Z, omega, m, np.diagonal(C, axis1=-2, axis2=-1), np.diagonal(K, axis1=-2, axis2=-1))
        if out.get("displacement") is not None:
            out["displacement"][...] = Z
            Z = out["displacement"]
        for k in KINDS:
            if out.get(k) is not None:
                out[k][...] = p[k]
                p[k] = out[k]
        if "total" in out or "share" in out:
            total_and_share(p, out)
        return Z, p
    Z = out.get("displacement")
    Z = np.empty((F, n), dtype=complex) if Z is None else Z
    p = {k: np.empty((F, n)) if out.get(k) is None else out[k] for k in KINDS}
    if "total" in out or "share" in out:
        p["total"] = np.empty(F) if out.get("total") is None else out["total"]
        p["share"] = np.empty((F, n)) if out.get("share") is None else out["share"]
    drive = _compiled_drive(force, F)
    if drive is not None:                            # the fused compiled loop (harmonic.engine.compiled)
        _compiled(m, C, K, omega, force, drive, Z, p)
        return Z, p
    coef = [(k, c.reshape(n, 1)) for k, c in
            (("elasticity", np.diagonal(K)), ("loss", _SQRT3 * np.diagonal(C)), ("inertia", m))]
    ws = {}

    def powers(lo, hi, w, Zb):                       # rows = points: long inner loops over the chunk
        b, key = hi - lo, (threading.get_ident(), hi - lo)   # scratch per thread (threads= of the kernel)
        if key not in ws:
            ws[key] = np.empty((n, b)), np.empty((n, b)), np.empty(b)
        a, t, u = ws[key]
        Zt = Zb.T
        np.square(Zt.real, out=a)
        a += np.square(Zt.imag, out=t)                # |Z|^2
        np.multiply(w, _RSQRT8, out=u)
        for kind, c in coef:                          # times w/sqrt(8), w^2/sqrt(8), w^3/sqrt(8)
            a *= u if kind == "elasticity" else w
            np.multiply(a, c, out=p[kind][lo:hi].T)
        if "total" in p:                              # eq. 4.9, as total_and_share, rows = points
            np.add(p["inertia"][lo:hi].T, p["loss"][lo:hi].T, out=t)
            t += p["elasticity"][lo:hi].T
            tot = p["total"][lo:hi]
            np.sum(t, axis=0, out=tot)
            np.divide(100.0, tot, out=u)
            np.multiply(t, u, out=p["share"][lo:hi].T)

    solve_symmetric(m, C, K, omega, force, out=Z, on_chunk=powers)
    return Z, p


def _one_model(m, C, K, omega, force) -> bool:
    """One symmetric model (no parameter batch axes) over at least SMALL_BATCH frequencies: the kernels' case."""
    n = m.shape[-1]
    return (m.shape == (n,) and C.shape == K.shape == (n, n) and force.shape == (n,) and omega.ndim == 1
            and omega.size >= SMALL_BATCH and np.array_equal(C, C.T) and np.array_equal(K, K.T))


def _compiled_drive(force, frequencies: int) -> int | None:
    """The drive point's index if the compiled kernel applies (one forced point, enough frequencies), else None."""
    drive = np.flatnonzero(force)
    return int(drive[0]) if drive.size == 1 and use_compiled(frequencies) else None


def _compiled_job(m, C, K, omega, force, drive: int, Z, p: dict):
    """The :class:`harmonic.engine.compiled.Job` of one model and the function that completes it after the run.

    The completion re-solves the flagged frequencies with pivoting (e.g. an
    undamped system at a resonance; ``np.linalg.LinAlgError`` if singular).
    """
    F, n = omega.size, m.size
    nz = (K != 0) | (C != 0)
    plan = _cached_plan(n, np.packbits(nz | nz.T).tobytes(), np.packbits(force != 0).tobytes())
    full = dict(p)
    if full.get("total") is None:          # not setdefault: that would allocate them even when given
        full["total"] = np.empty(F)
    if full.get("share") is None:
        full["share"] = np.empty((F, n))
    job = prepare(plan, m, C, K, omega, float(force[drive]), drive, full | {"displacement": Z}, growth=GROWTH)

    def finish():
        if job.flag.any():
            idx = np.flatnonzero(job.flag)
            Zf = _fallback(m, C, K, omega, force, (F,), idx)
            q = total_and_share(steady_powers(Zf, omega[idx], m, np.diagonal(C), np.diagonal(K)))
            Z[idx] = Zf
            for k in (*KINDS, "total", "share"):
                full[k][idx] = q[k]
        return Z, p

    return job, finish


def _compiled(m, C, K, omega, force, drive: int, Z, p: dict) -> None:
    """:func:`steady_response` by :mod:`harmonic.engine.compiled`; flagged frequencies re-solved with pivoting."""
    job, finish = _compiled_job(m, C, K, omega, force, drive, Z, p)
    run([job])
    finish()


def steady_response_many(problems) -> list:
    """:func:`steady_response` of several models, in one threaded pass where the compiled kernel applies.

    Parameters
    ----------
    problems : list of (m, C, K, omega, force, out)
        Arguments of :func:`steady_response` for each model; ``out`` must hold
        every array (``"displacement"``, the :data:`KINDS`, ``"total"``, ``"share"``).

    Returns
    -------
    list of callable
        One per problem: calling it completes that problem and returns
        ``(Z, powers)`` as :func:`steady_response` does (the frequencies the
        compiled kernel flagged are re-solved then; an undamped resonance raises
        ``np.linalg.LinAlgError`` there, so the caller knows which model).
        Where the compiled kernel does not apply, the call runs
        :func:`steady_response` itself.

    Examples
    --------
    >>> m, C, K = np.array([2.0]), np.array([[4.0]]), np.array([[800.0]])
    >>> w = np.array([10.0, 20.0])
    >>> out = {k: np.empty((2, 1)) for k in (*KINDS, "share")} | {"total": np.empty(2),
    ...                                                          "displacement": np.empty((2, 1), dtype=complex)}
    >>> done = steady_response_many([(m, C, K, w, np.array([1.0]), out)])
    >>> Z, p = done[0]()
    >>> p["share"][:, 0]
    array([100., 100.])
    """
    jobs, finishers = [], []
    for m, C, K, omega, force, out in problems:
        m, C, K, omega, force = (np.asarray(x, dtype=float) for x in (m, C, K, omega, force))
        drive = _compiled_drive(force, omega.size) if _one_model(m, C, K, omega, force) else None
        if drive is None:
            finishers.append(lambda a=(m, C, K, omega, force), o=out: steady_response(*a, out=o))
            continue
        p = {k: out[k] for k in (*KINDS, "total", "share")}
        job, finish = _compiled_job(m, C, K, omega, force, drive, out["displacement"], p)
        jobs.append(job)
        finishers.append(finish)
    if jobs:
        run(jobs)
    return finishers
