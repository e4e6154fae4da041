"""Means and RMS of products of harmonic signals; the paper's steady RMS powers from amplitudes.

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

__all__ = ["KINDS", "product_mean", "product_rms", "steady_powers", "total_and_share"]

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
        Displacement amplitudes [m] (:func:`harmonic.engine.steady.displacement`).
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
