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

__all__ = ["KINDS", "product_mean", "product_rms", "steady_powers"]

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
    """
    Z = np.asarray(Z)
    w = np.asarray(omega, dtype=float)[..., None]
    V = 1j * w * Z
    A = -(w**2) * Z
    return {
        "inertia": np.asarray(m) * product_rms(A, V),
        "loss": np.asarray(Cd) * product_rms(V, V),
        "elasticity": np.asarray(Kd) * product_rms(Z, V),
    }
