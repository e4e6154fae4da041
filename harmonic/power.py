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

import numpy as np

from .fastsolve import solve_symmetric

__all__ = ["KINDS", "product_mean", "product_rms", "steady_powers", "steady_response"]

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
    temporaries.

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
        Arrays to fill: ``"displacement"`` (F, n) complex and any of
        :data:`KINDS` (F, n) float; views into larger arrays are fine.

    Returns
    -------
    Z : ndarray, shape (F, n), complex
        Displacement amplitudes [m].
    powers : dict of str to ndarray, shape (F, n)
        RMS power of inertia, loss and elasticity [W].

    Examples
    --------
    >>> from harmonic.solve import displacement
    >>> m, C, K = np.array([2.0]), np.array([[4.0]]), np.array([[800.0]])
    >>> w = np.array([10.0, 20.0, 30.0])
    >>> Z, p = steady_response(m, C, K, w, [1.0])
    >>> q = steady_powers(displacement(m, C, K, w, [1.0]), w, m, [4.0], [800.0])
    >>> all(np.allclose(p[k], q[k], rtol=1e-14, atol=0) for k in KINDS)
    True
    """
    m, C, K, omega, force = (np.asarray(x, dtype=float) for x in (m, C, K, omega, force))
    F, n = omega.size, m.shape[-1]
    if m.shape != (n,) or C.shape != (n, n) or K.shape != (n, n) or force.shape != (n,) or omega.ndim != 1 \
            or not (np.array_equal(C, C.T) and np.array_equal(K, K.T)):
        from .solve import displacement

        Z = displacement(m, C, K, omega, force)
        return Z, steady_powers(Z, omega, m, np.diagonal(C, axis1=-2, axis2=-1), np.diagonal(K, axis1=-2, axis2=-1))
    out = dict(out or {})
    Z = out.get("displacement")
    if Z is None:
        Z = np.empty((F, n), dtype=complex)
    p = {k: out[k] if out.get(k) is not None else np.empty((F, n)) for k in KINDS}
    coef = {"elasticity": np.diagonal(K).copy(), "loss": _SQRT3 * np.diagonal(C), "inertia": m}
    ws = {}

    def powers(lo, hi, w, Zb):
        b = hi - lo
        if b not in ws:
            ws[b] = np.empty((b, n)), np.empty((b, n)), np.empty((b, 1))
        a, t, u = ws[b]
        np.square(Zb.real, out=a)
        a += np.square(Zb.imag, out=t)                        # |Z|^2
        np.multiply(np.reshape(w, (-1, 1)), _RSQRT8, out=u)    # w / sqrt(8)
        for kind in ("elasticity", "loss", "inertia"):        # times w, w^2, w^3
            a *= u if kind == "elasticity" else np.reshape(w, (-1, 1))
            np.multiply(a, coef[kind], out=p[kind][lo:hi])

    solve_symmetric(m, C, K, omega, force, out=Z, on_chunk=powers)
    return Z, p


_RSQRT8 = 1.0 / np.sqrt(8.0)
_SQRT3 = np.sqrt(3.0)
