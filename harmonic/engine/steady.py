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

from .blas import blas_threads
from .compiled import _engine, _pool, available, installed, prepare, run, threads, use_compiled
from .cost import choose
from ..errors import HarmonicError
from .elimination import GROWTH, SMALL_BATCH, _fallback, as_batch, chunk_size, plan_for, solve_symmetric
from .products import _RSQRT8, _SQRT3, KINDS, steady_powers, total_and_share

__all__ = ["dynamic_stiffness", "displacement", "reference_displacement", "steady_response",
           "steady_response_many", "steady_batch", "engine_for", "check_finite", "all_clean", "exact_shares"]

#: Batch elements handled per chunk by :func:`reference_displacement` (bounded memory) ...
CHUNK = 1 << 15

#: ... and at most this many bytes of stacked dynamic stiffness per chunk.
STACK = 1 << 25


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
    m, C, K = (np.asarray(x, dtype=float) for x in (m, C, K))
    w = np.asarray(omega, dtype=float)[..., None, None]
    n = m.shape[-1]
    D = np.empty(np.broadcast_shapes(K.shape, C.shape, w.shape, m.shape[:-1] + (n, n)), dtype=complex)
    D.real[...] = K                                   # two passes over the stack, no complex temporaries
    np.multiply(w, C, out=D.imag)
    i = np.arange(n)
    D.real[..., i, i] -= w[..., 0] ** 2 * m
    return D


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
    step = max(16, min(CHUNK, STACK // (16 * n * n)))
    for lo in range(0, size, step):
        s = slice(lo, lo + step)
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
    (eq. 4.9), as :func:`harmonic.sweep` defines them. One model goes through
    :func:`steady_batch` (the kernel chosen by :mod:`harmonic.engine.cost`).

    Parameters
    ----------
    m : array_like, shape (n,)
        Diagonal of the mass matrix [kg] (one model; batched parameters of one
        pattern go through :func:`steady_batch`).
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
    full = {k: (np.empty((F, n), dtype=complex if k == "displacement" else float) if out.get(k) is None
                else out[k]) for k in ("displacement", *KINDS, "share")}
    full["total"] = np.empty(F) if out.get("total") is None else out["total"]
    steady_batch(m[None], C[None], K[None], omega, force[None],
                 out={k: v[None] for k, v in full.items()})
    p = {k: full[k] for k in KINDS}
    if "total" in out or "share" in out:
        p["total"], p["share"] = full["total"], full["share"]
    return full["displacement"], p


_LOCAL = threading.local()


def _scratch(n: int, b: int):
    """This thread's scratch rows ``(n, b), (n, b), (b,)`` for the powers of a chunk (kept for reuse)."""
    cache = getattr(_LOCAL, "scratch", None)
    if cache is None or cache[0].shape != (n, b):
        cache = _LOCAL.scratch = (np.empty((n, b)), np.empty((n, b)), np.empty(b))
    return cache


def _one_model(m, C, K, omega, force) -> bool:
    """One symmetric model (no parameter batch axes) over at least SMALL_BATCH frequencies: the kernels' case."""
    n = m.shape[-1]
    return (m.shape == (n,) and C.shape == K.shape == (n, n) and force.shape == (n,) and omega.ndim == 1
            and omega.size >= SMALL_BATCH and np.array_equal(C, C.T) and np.array_equal(K, K.T))


def _compiled_drive(force, frequencies: int) -> int | None:
    """The drive point's index if the compiled kernel applies (one forced point, enough frequencies), else None."""
    drive = np.flatnonzero(force)
    return int(drive[0]) if drive.size == 1 and use_compiled(frequencies) else None


def _drive_of(force) -> int | None:
    """The one forced point of every model of a batch ``force`` (G, n), or None."""
    nz = np.any(force != 0, axis=0)
    drive = np.flatnonzero(nz)
    return int(drive[0]) if drive.size == 1 else None


def engine_for(m, C, K, omega, force, *, lanes: int | None = None) -> str:
    """The kernel :func:`steady_batch` runs for these inputs (``"lapack"``, ``"numpy"`` or ``"compiled"``).

    The cheapest by :func:`harmonic.engine.cost.choose`, among the kernels that
    apply: the elimination needs symmetric ``C``, ``K`` and the compiled kernel one
    forced point; ``HARMONIC_ENGINE=numpy`` leaves the compiled kernel out,
    ``HARMONIC_ENGINE=numba`` takes it whenever it applies. ``lanes``: the
    number of lanes to cost (default G x F of the inputs), e.g. a whole run
    done in chunks.

    Examples
    --------
    >>> m, C, K = np.ones((1, 2)), np.eye(2)[None], 10 * np.eye(2)[None]
    >>> engine_for(m, C, K, np.ones(3), np.array([[0.0, 1.0]]))
    'lapack'
    """
    m, C, K, omega, force = (np.asarray(x, dtype=float) for x in (m, C, K, omega, force))
    lanes = m.shape[0] * omega.size if lanes is None else int(lanes)
    symmetric = _symmetric(C) and _symmetric(K)
    if not symmetric:
        return "lapack"
    drive = _drive_of(force)
    compiled_ok = drive is not None and _engine() != "numpy" and installed()   # numba not imported here
    if compiled_ok and _engine() == "numba":
        return "compiled"
    if lanes < SMALL_BATCH:
        return "lapack"
    return choose(plan_for(K, C, force), lanes, compiled=compiled_ok)


def steady_batch(m, C, K, omega, force, *, out: dict | None = None, engine: str | None = None):
    """Displacement, steady RMS powers, total and shares of G models of one pattern over F frequencies.

    One pass: each chunk of lanes (model, frequency) is solved and its powers
    (:func:`steady_powers`), total and shares (eq. 4.9) computed while it is in
    cache, by the kernel :func:`engine_for` chooses (compiled, numpy elimination
    or LAPACK; they agree to about 1e-13). Lanes the elimination flags are solved
    again with partial pivoting; a singular one (an undamped resonance) raises
    ``np.linalg.LinAlgError``.

    Parameters
    ----------
    m : array_like, shape (G, n)
        Mass diagonals [kg] (tool mass included).
    C, K : array_like, shape (G, n, n)
        Damping [N s/m] and stiffness [N/m] matrices (one sparsity pattern).
    omega : array_like, shape (F,)
        Angular frequencies [rad/s].
    force : array_like, shape (G, n)
        Force amplitudes [N] (F0 on the drive point).
    out : dict, optional, keyword-only
        Arrays to fill (views are fine): ``"displacement"`` (G, F, n) complex,
        ``"inertia"``, ``"loss"``, ``"elasticity"``, ``"share"`` (G, F, n) and
        ``"total"`` (G, F); missing ones are allocated.
    engine : str, optional, keyword-only
        Force a kernel (``"lapack"``, ``"numpy"``, ``"compiled"``); tests and benchmarks.

    Returns
    -------
    Z : ndarray, shape (G, F, n), complex
    powers : dict of str to ndarray
        ``"inertia"``, ``"loss"``, ``"elasticity"``, ``"share"`` (G, F, n) and ``"total"`` (G, F).

    Examples
    --------
    Two one-mass models at once, against the closed form ``Z = F0 / (k - w^2 m + i w c)``:

    >>> m, C, K = np.array([[2.0], [3.0]]), np.array([[[4.0]], [[5.0]]]), np.array([[[800.0]], [[900.0]]])
    >>> w = np.array([10.0, 20.0])
    >>> Z, p = steady_batch(m, C, K, w, np.ones((2, 1)))
    >>> bool(np.allclose(Z[1, :, 0], 1.0 / (900.0 - 3.0 * w**2 + 5j * w), rtol=1e-14))
    True
    >>> p["total"].shape, p["share"][0, :, 0].tolist()
    ((2, 2), [100.0, 100.0])
    """
    m, C, K, omega, force = (np.asarray(x, dtype=float) for x in (m, C, K, omega, force))
    G, n, F = m.shape[0], m.shape[-1], omega.size
    out = dict(out or {})
    for k in ("displacement", *KINDS, "share"):
        if out.get(k) is None:
            out[k] = np.empty((G, F, n), dtype=complex if k == "displacement" else float)
    if out.get("total") is None:
        out["total"] = np.empty((G, F))
    engine = engine or engine_for(m, C, K, omega, force)
    if engine == "compiled" and not available():     # numba found but not importable (broken install)
        engine = "numpy"
    if engine == "compiled":
        job, finish = _compiled_batch(m, C, K, omega, force, out)
        run([job])
        finish()
    elif engine == "numpy":
        _numpy_batch(m, C, K, omega, force, out)
    else:
        _lapack_batch(m, C, K, omega, force, out)
    return out["displacement"], {k: out[k] for k in (*KINDS, "total", "share")}


def check_finite(m, C, K, frequency, force, out: dict, *, name: str) -> None:
    """Raise a one-line HarmonicError where a result of :func:`steady_batch` is not finite; no silent NaN.

    Every total must be finite (else: an undamped resonance, or a frequency too
    high for double precision; the message names the model and the first such
    frequency). A share that is not finite while its total is (the powers
    underflow: a total of 0 W or a subnormal one, e.g. a tool mass of 1e300 kg)
    is computed exactly instead by :func:`exact_shares`; one that still is not
    finite is an error too.

    Parameters
    ----------
    m, C, K, force : as :func:`steady_batch`, (G, n), (G, n, n), (G, n)
    frequency : ndarray, shape (F,)
        Frequencies [Hz] (for the message).
    out : dict
        The results (views (G, F, n), ``"total"`` (G, F)); ``"share"`` is repaired in place.
    name : str, keyword-only
        The model's name for the message.
    """
    total = out["total"]
    frequency = np.asarray(frequency, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        ok = math.isfinite(float(np.sum(total)))           # one pass, no temporaries, in the common case
        high = ~np.isfinite((2.0 * np.pi * frequency) ** 2)   # w^2 overflows: D is not representable
    if not ok or high.any():
        broken = ~np.isfinite(total) | high
        if broken.any():
            f = float(frequency[np.nonzero(broken)[-1][0]])
            raise HarmonicError(f"frequency {f!r} Hz: the response of {name!r} is not finite (an undamped "
                                "resonance, or a frequency too high for double precision)")
    small = total < _TINY                                  # the shares of a total below this may be inexact
    if not small.any():
        return
    g, i = np.nonzero(small)
    share = out["share"]
    for h in np.unique(g):
        idx = i[g == h]
        share[h, idx] = exact_shares(m[h], C[h], K[h], 2.0 * np.pi * np.asarray(frequency)[idx], force[h])
    if not np.isfinite(share[g, i]).all():
        f = float(np.asarray(frequency)[i[~np.isfinite(share[g, i]).all(-1)][0]])
        raise HarmonicError(f"frequency {f!r} Hz: the shares of {name!r} cannot be computed (the response "
                            "is below the range of double precision)")


#: Totals below this [W] get their shares from :func:`exact_shares` (the powers are near underflow).
_TINY = 1e-290


def all_clean(total, frequency) -> bool:
    """True when :func:`check_finite` has nothing to do for any of these totals (..., F) [W] and frequencies [Hz].

    That is: every total finite and at least :data:`_TINY`, and ``w^2`` finite at
    the highest frequency (``(2 pi f)^2`` grows with ``f``, rounding included). One
    pass over the totals: a sweep of many models checks them all at once and runs
    :func:`check_finite` per model only if this is False.

    Examples
    --------
    >>> all_clean(np.array([[1.0, 2.0]]), np.array([16.0, 30.0])), all_clean(np.array([0.0]), np.array([16.0]))
    (True, False)
    """
    total = np.asarray(total, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        return (math.isfinite(float(np.sum(total))) and float(np.min(total)) >= _TINY
                and math.isfinite(float(np.square(2.0 * np.pi * np.max(frequency)))))


def exact_shares(m, C, K, omega, force):
    """The shares (eq. 4.9) [%] of one model, exact where the powers themselves underflow: (F, n).

    The shares do not depend on the force amplitude, so the system is solved
    again (``np.linalg.solve``) with the force scaled by a power of two that
    brings the largest amplitude near 1, and the shares are formed in the log
    domain: ``share_j = 100 q_j |Z_j|^2 / sum_k q_k |Z_k|^2`` with
    ``q_j = K_jj + sqrt 3 C_jj w + m_j w^2`` (the powers of
    :func:`steady_powers` without the common factor ``w / sqrt 8``).

    Examples
    --------
    A tool mass of 1e300 kg: every power underflows to 0 W, the shares do not.

    >>> m, C, K = np.array([1.0, 1e300]), np.array([[3.0, -1.0], [-1.0, 1.0]]), np.array([[3e4, -1e4], [-1e4, 1e4]])
    >>> s = exact_shares(m, C, K, np.array([100.0]), np.array([0.0, 200.0]))
    >>> bool(np.isclose(s.sum(), 100.0)), bool(s[0, 1] > 99.9)
    (True, True)
    """
    m, C, K, omega, force = (np.asarray(x, dtype=float) for x in (m, C, K, omega, force))
    D = dynamic_stiffness(m, C, K, omega)
    with np.errstate(all="ignore"):
        Z = np.linalg.solve(D, np.broadcast_to(force.astype(complex), omega.shape + force.shape)[..., None])[..., 0]
        _, e = np.frexp(np.max(np.abs(Z), axis=-1))
        scale = np.ldexp(1.0, np.clip(-e, -1000, 1000))[:, None]
        Z = np.linalg.solve(D, (force * scale).astype(complex)[..., None])[..., 0]
        w = omega[:, None]
        logq = np.logaddexp(np.logaddexp(np.log(np.diagonal(K)) + 0 * w, np.log(_SQRT3 * np.diagonal(C)) + np.log(w)),
                            np.log(m) + 2 * np.log(w))
        logp = logq + 2 * np.log(np.abs(Z))
        top = np.max(logp, axis=-1, keepdims=True)
        r = np.exp(logp - top)
        return 100.0 * r / np.sum(r, axis=-1, keepdims=True)


def _coefficients(m, C, K):
    """Per model and point (G, n): ``K_jj``, ``C_jj``, ``m_j`` of the steady powers (:func:`steady_powers`)."""
    return (np.diagonal(K, axis1=-2, axis2=-1), np.diagonal(C, axis1=-2, axis2=-1), m)


def _store(out: dict, sl, Z, m, C, K, w) -> None:
    """Powers, total and shares of lanes ``sl`` = (models, frequencies) from their ``Z`` (g, f, n) (eq. 4.2-4.9).

    Computed point-major, (g, n, f): unit stride for the sweep's point-major arrays.
    """
    g = sl[0]
    kd, cd, md = (x[g, :, None] for x in _coefficients(m, C, K))

    def T(name):
        return out[name][sl].transpose(0, 2, 1)

    out["displacement"][sl] = Z
    Zt = T("displacement")
    a = np.square(Zt.real)
    a += np.square(Zt.imag)                          # |Z|^2
    a *= w * _RSQRT8
    np.multiply(a, kd, out=T("elasticity"))
    a *= w
    loss = T("loss")
    np.multiply(a, cd, out=loss)
    loss *= _SQRT3                                   # in the order of steady_powers: the same bits
    a *= w
    np.multiply(a, md, out=T("inertia"))
    np.add(T("inertia"), T("loss"), out=a)
    a += T("elasticity")                             # per point
    tot = out["total"][sl]
    np.sum(a, axis=1, out=tot)
    np.multiply(a, (100.0 / tot)[:, None, :], out=T("share"))


def _numpy_batch(m, C, K, omega, force, out: dict) -> None:
    """:func:`steady_batch` by the numpy elimination, grouped (model-major lanes), chunk by chunk."""
    F = omega.size
    same = bool(np.all(force == force[:1]))

    def powers(lo, hi, w, Zb):
        g0, f0 = divmod(lo, F)
        b = hi - lo
        g = 1 if f0 or b <= F else b // F
        fl = b // g
        sl = (slice(g0, g0 + g), slice(f0, f0 + fl))
        _store(out, sl, Zb.reshape(g, fl, -1), m, C, K, np.asarray(w)[:fl])

    f = force[0] if same else force[:, None]
    solve_symmetric(m[:, None], C[:, None], K[:, None], omega, f, out=False, on_chunk=powers)


def _lapack_batch(m, C, K, omega, force, out: dict) -> None:
    """:func:`steady_batch` by batched ``np.linalg.solve``, a model and a chunk of frequencies at a time.

    Each chunk's stack ``D`` is built from the model's own matrices (no broadcast
    copies of ``C``, ``K`` per lane), at most :data:`STACK` bytes of it. The chunks
    are spread over :func:`harmonic.engine.compiled.threads` threads (contiguous
    runs of chunks, ``np.linalg.solve`` releases the GIL) with one BLAS thread
    each (:func:`harmonic.engine.blas.blas_threads`): OpenBLAS's own threads on
    matrices of 100-200 points cost 5-15x more than one at load 4 on 2 cores.
    Every lane is computed the same way whatever the split.
    """
    G, F, n = m.shape[0], omega.size, m.shape[-1]
    step = max(16, min(CHUNK, STACK // (16 * n * n)))
    tasks = [(g, lo) for g in range(G) for lo in range(0, F, step)]

    def work(part):
        for g, lo in part:
            w = omega[lo:lo + step]
            rhs = np.broadcast_to(force[g].astype(complex), (w.size, n))[..., None]
            Z = np.linalg.solve(dynamic_stiffness(m[g], C[g], K[g], w), rhs)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                _store(out, (slice(g, g + 1), slice(lo, lo + w.size)), Z[None, :, :, 0], m, C, K, w)

    nt = max(1, min(threads(), len(tasks), G * F * n * n // _LAPACK_SPLIT))
    with blas_threads(1):
        if nt == 1:
            work(tasks)
            return
        parts = [tasks[len(tasks) * t // nt:len(tasks) * (t + 1) // nt] for t in range(nt)]
        futures = [_pool(nt - 1).submit(work, part) for part in parts[1:]]
        work(parts[0])
        for fut in futures:
            fut.result()


#: Lanes x n^2 per extra thread of :func:`_lapack_batch` (below it, one thread: the split costs more).
_LAPACK_SPLIT = 1 << 22


def _compiled_batch(m, C, K, omega, force, out: dict):
    """The :class:`harmonic.engine.compiled.Job` of a batch and the function that completes it after the run.

    The completion re-solves the flagged lanes with pivoting (e.g. an undamped
    system at a resonance; ``np.linalg.LinAlgError`` if singular).
    """
    drive = _drive_of(force)
    plan = plan_for(K, C, force)
    job = prepare(plan, m, C, K, omega, force[:, drive], drive, out, growth=GROWTH)

    def finish():
        flag = job.flag.reshape(m.shape[0], omega.size)
        if flag.any():
            for g in np.flatnonzero(flag.any(axis=1)):
                idx = np.flatnonzero(flag[g])
                Zf = _fallback(m[g], C[g], K[g], omega, force[g], (omega.size,), idx)
                sub = {k: v[g:g + 1, idx] for k, v in out.items()}
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    _store(sub, (slice(None), slice(None)), Zf[None], m[g:g + 1], C[g:g + 1], K[g:g + 1],
                           omega[idx])
                for k, v in sub.items():
                    out[k][g:g + 1, idx] = v

    return job, finish


def steady_response_many(problems, *, stacked: dict | None = None) -> list:
    """:func:`steady_response` of several models, in as few kernel passes as possible.

    Consecutive models over the same few frequencies (fewer than half a chunk) are
    solved together as one batch (:func:`steady_batch`, padded to a common size by
    :func:`_padded`: the numpy kernel's fixed cost is paid once per group); the
    others one by one, all compiled ones in one threaded pass.

    Parameters
    ----------
    problems : list of (m, C, K, omega, force, out)
        Arguments of :func:`steady_response` for each model; ``out`` must hold
        every array (``"displacement"``, the :data:`KINDS`, ``"total"``, ``"share"``).
    stacked : dict, optional, keyword-only
        The arrays the ``out`` of the problems are views of: ``"total"`` (P, F) and
        the others (P, F, N), problem p's ``out`` being ``[p, :, :n_p]`` of them
        (:func:`harmonic.sweep` does so). A batch of models is then solved into
        them directly, without a copy; the padding ``[p, :, n_p:]`` is overwritten
        (with zeros), for the caller to fill.

    Returns
    -------
    list of callable
        One per problem: calling it completes that problem and returns
        ``(Z, powers)`` as :func:`steady_response` does (the lanes the compiled
        kernel flagged are re-solved then; an undamped resonance raises
        ``np.linalg.LinAlgError`` there, so the caller knows which model).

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
    probs = [tuple(np.asarray(x, dtype=float) for x in pr[:5]) + (pr[5],) for pr in problems]
    keys = [_group_key(pr) for pr in probs]
    groups, i = [], 0
    while i < len(probs):                     # runs of one pattern, drive and frequency grid
        j = i + 1
        while keys[i] is not None and j < len(probs) and keys[j] == keys[i] \
                and np.array_equal(probs[j][3], probs[i][3]):
            j += 1
        groups.append((i, j))
        i = j
    finishers = [None] * len(probs)
    jobs = []
    for i, j in groups:
        members = probs[i:j]
        if keys[i] is None and not _one_model(*members[0][:5]):
            m, C, K, omega, force, out = members[0]
            finishers[i] = (lambda a=(m, C, K, omega, force), o=out: steady_response(*a, out=o))
            continue
        m, C, K, force = _padded(members)
        omega = members[0][3]
        outs = [pr[5] for pr in members]
        engine = engine_for(m, C, K, omega, force)
        if engine == "compiled" and not available():
            engine = "numpy"
        if engine == "compiled":
            parts = [_compiled_batch(m[g:g + 1], C[g:g + 1], K[g:g + 1], omega, force[g:g + 1],
                                     {k: o[k][None] for k in ("displacement", *KINDS, "total", "share")})
                     for g, o in enumerate(outs)]
            jobs.extend(job for job, _ in parts)
            for g, (o, (_, fin)) in enumerate(zip(outs, parts)):
                finishers[i + g] = (lambda fin=fin, o=o: (fin(), _result(o))[1])
            continue
        state = {}

        def compute(g, m=m, C=C, K=K, omega=omega, force=force, outs=outs, engine=engine, state=state, i=i, j=j):
            if "done" not in state:
                state["done"] = True
                direct = len(outs) == 1 or (stacked is not None and m.shape[-1] <= stacked["displacement"].shape[-1])
                if len(outs) == 1:
                    tmp = {k: outs[0][k][None] for k in ("displacement", *KINDS, "total", "share")}
                elif direct:                  # the caller's arrays, padding included
                    tmp = {k: v[i:j] if k == "total" else v[i:j, :, :m.shape[-1]] for k, v in stacked.items()}
                else:
                    tmp = {k: np.empty((len(outs), omega.size) + ((m.shape[-1],) if k != "total" else ()),
                                       dtype=outs[0][k].dtype)
                           for k in ("displacement", *KINDS, "total", "share")}
                try:
                    steady_batch(m, C, K, omega, force, out=tmp, engine=engine)
                except np.linalg.LinAlgError:
                    state["failed"] = True
                if not direct and "failed" not in state:
                    for h, o in enumerate(outs):
                        for k in tmp:
                            o[k][...] = tmp[k][h] if k == "total" else tmp[k][h][:, :o[k].shape[-1]]
            if "failed" in state:             # find which model is singular: one at a time
                o, n = outs[g], outs[g]["displacement"].shape[-1]
                steady_batch(m[g:g + 1, :n], C[g:g + 1, :n, :n], K[g:g + 1, :n, :n], omega, force[g:g + 1, :n],
                             out={k: o[k][None] for k in ("displacement", *KINDS, "total", "share")})
            return _result(outs[g])

        for g in range(j - i):
            finishers[i + g] = (lambda g=g, compute=compute: compute(g))
    if jobs:
        run(jobs)
    return finishers


def _padded(members):
    """``m (G, N), C, K (G, N, N), force (G, N)`` of models of up to N points, padded to N.

    A model of n < N points gets N - n dummy points of no mass, no damping, unit
    stiffness to ground, no force and no coupling: their amplitude is exactly 0,
    every operation the elimination does with their (zero) coupling entries adds an
    exact zero, and their powers are 0 W, so the real points' numbers are those of
    the model alone (bit for bit when the elimination order of its points is the
    same). One batch then serves models of different sizes and patterns.
    """
    N = max(pr[0].shape[-1] for pr in members)
    G = len(members)
    m, C, K, force = np.zeros((G, N)), np.zeros((G, N, N)), np.zeros((G, N, N)), np.zeros((G, N))
    for g, (mg, Cg, Kg, _, fg, _) in enumerate(members):
        n = mg.shape[-1]
        m[g, :n], C[g, :n, :n], K[g, :n, :n], force[g, :n] = mg, Cg, Kg, fg
        K[g, range(n, N), range(n, N)] = 1.0
    return m, C, K, force


def _group_key(problem):
    """What must agree for models to share a batch (pattern, drive, F), or None if the model is not batchable."""
    m, C, K, omega, force, _ = problem
    if not _one_model(m, C, K, omega, force):
        return None
    plan = plan_for(K, C, force)
    if omega.size > chunk_size(plan) // 2:   # grouping pays for few frequencies only; alone, no copies
        return None
    return omega.size                        # models of other patterns and sizes join too (see _padded)


def _result(out: dict):
    return out["displacement"], {k: out[k] for k in (*KINDS, "total", "share")}
