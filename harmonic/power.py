"""RMS power of inertia, loss and elasticity at each point, in steady state.

The power terms of row j of the energy equation (eq. 3.3, 3.4) that the paper
reports (eq. 4.2-4.7) use the diagonal coefficients of that row only:

- inertia     ``P_I,j = M_jj z''_j z'_j``
- loss        ``P_L,j = C_jj z'_j^2``
- elasticity  ``P_E,j = K_jj z_j z'_j``

where ``C_jj``, ``K_jj`` are the sums over the elements attached to point j and
``M_jj`` includes the tool mass on the drive point.

For two harmonics of the same frequency, ``x = Re(X e^{iwt})`` and
``y = Re(Y e^{iwt})``, the product is ``xy = Re(X conj(Y))/2 + Re(X Y e^{2iwt})/2``,
so over any whole number of periods

    mean(xy)   = Re(X conj(Y)) / 2
    mean(xy^2) = mean(xy)^2 + |X|^2 |Y|^2 / 8                    (DESIGN section 2)

(the same holds for ``Im(. e^{iwt})``, the convention of the displacement). With
``V = iwZ`` and ``A = -w^2 Z`` the inertia and elasticity products are in
quadrature (mean 0) and the loss product has mean ``C_jj |V|^2 / 2``.
"""

from __future__ import annotations

import threading

import numpy as np

from .compiled import prepare, run, use_compiled
from .fastsolve import GROWTH, SMALL_BATCH, _cached_plan, _fallback, solve_symmetric

__all__ = ["KINDS", "product_mean", "product_rms", "steady_powers", "steady_response", "steady_response_many",
           "total_and_share"]

#: The three kinds of power, in the paper's order.
KINDS = ("inertia", "loss", "elasticity")


def product_mean(X, Y):
    """Mean of ``x y`` over whole periods for same-frequency harmonics (..., ) -> (...)."""
    return 0.5 * np.real(X * np.conj(Y))


def product_rms(X, Y):
    """RMS of ``x y`` over whole periods for same-frequency harmonics (...) -> (...).

    Examples
    --------
    ``sin(t) * sin(t)`` has mean 1/2 and mean square 3/8:

    >>> float(product_rms(1.0, 1.0) ** 2)
    0.375
    """
    mean = product_mean(X, Y)
    return np.sqrt(mean**2 + np.abs(X) ** 2 * np.abs(Y) ** 2 / 8.0)


def steady_powers(Z, omega, m, Cd, Kd):
    """Steady-state RMS powers of inertia, loss and elasticity at every point.

    With ``V = iwZ`` and ``A = -w^2 Z`` the closed form of :func:`product_rms`
    reduces to functions of ``|Z|^2`` alone (the inertia and elasticity products
    are in quadrature, mean 0; the loss product has mean ``w^2 |Z|^2 / 2``):

        P_I = m_j  w^3 |Z_j|^2 / sqrt(8)
        P_L = C_jj w^2 |Z_j|^2 sqrt(3/8)     (sqrt(1/4 + 1/8))
        P_E = K_jj w   |Z_j|^2 / sqrt(8)

    so no complex temporaries are formed.

    Parameters
    ----------
    Z : array_like, shape (..., n), complex
        Displacement amplitudes [m] (:func:`harmonic.solve.displacement`).
    omega : array_like, shape (...)
        Angular frequency [rad/s].
    m, Cd, Kd : array_like, shape (..., n)
        Diagonals of M [kg], C [N s/m] and K [N/m].

    Returns
    -------
    dict of str to ndarray, shape (..., n)
        ``"inertia"``, ``"loss"``, ``"elasticity"``: RMS power [W] (eq. 4.2-4.7 in
        steady state).

    Examples
    --------
    >>> p = steady_powers(np.array([1e-3 + 0j]), 10.0, [2.0], [4.0], [100.0])
    >>> [round(float(p[k][0]), 9) for k in KINDS]
    [0.000707107, 0.000244949, 0.000353553]

    The same as the general product formula:

    >>> Z, w = np.array([3e-4 - 2e-4j]), 7.0
    >>> V, A = 1j * w * Z, -w**2 * Z
    >>> bool(np.allclose(steady_powers(Z, w, [2.0], [4.0], [100.0])["inertia"], 2.0 * product_rms(A, V)))
    True
    """
    Z = np.asarray(Z)
    w = np.asarray(omega, dtype=float)[..., None]
    m, Cd, Kd = (np.asarray(x, dtype=float) for x in (m, Cd, Kd))
    shape = np.broadcast_shapes(Z.shape, w.shape, m.shape, Cd.shape, Kd.shape)
    a = np.square(Z.real, dtype=float)
    if np.iscomplexobj(Z):
        a += np.square(Z.imag)                       # |Z|^2
    if a.shape != shape:
        a = np.broadcast_to(a, shape).copy()
    a *= w * _RSQRT8                                 # w |Z|^2 / sqrt(8)
    elasticity = np.multiply(Kd, a)
    a *= w                                           # w^2 |Z|^2 / sqrt(8)
    loss = np.multiply(Cd, a)
    loss *= _SQRT3
    a *= w                                           # w^3 |Z|^2 / sqrt(8)
    a *= m
    return {"inertia": a, "loss": loss, "elasticity": elasticity}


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
        through :func:`harmonic.solve.displacement` and :func:`steady_powers`).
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
    >>> from harmonic.solve import displacement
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
        from .solve import displacement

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
    if drive is not None:                            # the fused compiled loop (harmonic.compiled)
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
    """The :class:`harmonic.compiled.Job` of one model and the function that completes it after the run.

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
    """:func:`steady_response` by :mod:`harmonic.compiled`; flagged frequencies re-solved with pivoting."""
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


def total_and_share(p: dict, out: dict | None = None) -> dict:
    """Add the total over the points and the shares (eq. 4.9) to a dict of powers, in place.

    ``total = sum_j (P_I,j + P_L,j + P_E,j)`` (..., ) [W] and
    ``share_j = 100 (P_I,j + P_L,j + P_E,j) / total`` (..., n) [%], the
    definitions of :func:`harmonic.sweep`.

    Parameters
    ----------
    p : dict of str to ndarray, shape (..., n)
        ``"inertia"``, ``"loss"``, ``"elasticity"`` [W]; ``"total"`` (...) and
        ``"share"`` (..., n) are filled in place when present, else added.
    out : dict, optional
        Arrays for ``"total"`` and ``"share"`` (used when ``p`` has none).

    Returns
    -------
    dict
        ``p`` itself.

    Examples
    --------
    >>> p = total_and_share({"inertia": np.array([1.0, 2.0]), "loss": np.array([0.5, 0.5]),
    ...                      "elasticity": np.array([0.5, 0.5])})
    >>> float(p["total"]), p["share"].tolist()
    (5.0, [40.0, 60.0])
    """
    out = out or {}
    if "total" not in p:
        p["total"] = np.empty(p["inertia"].shape[:-1]) if out.get("total") is None else out["total"]
    if "share" not in p:
        p["share"] = np.empty(p["inertia"].shape) if out.get("share") is None else out["share"]
    per_point = np.add(p["inertia"], p["loss"])
    per_point += p["elasticity"]
    np.sum(per_point, axis=-1, out=p["total"])
    np.multiply(per_point, 100.0 / p["total"][..., None], out=p["share"])
    return p


_RSQRT8 = 1.0 / np.sqrt(8.0)
_SQRT3 = np.sqrt(3.0)
