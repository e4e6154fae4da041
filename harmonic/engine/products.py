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
    mean(xy^2) = mean(xy)^2 + |X|^2 |Y|^2 / 8                    (:doc:`/guide/steady`)

(the same holds for ``Im(. e^{iwt})``, the convention of the displacement). With
``V = iwZ`` and ``A = -w^2 Z`` the inertia and elasticity products are in
quadrature (mean 0) and the loss product has mean ``C_jj |V|^2 / 2``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["KINDS", "product_mean", "product_rms", "steady_powers", "total_and_share", "sample_count",
           "periodic_samples", "periodic_powers", "periodic_mean", "gaussian_powers"]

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


# ------------------------------------------------------------------ multi-harmonic and random excitation
def sample_count(harmonics: int) -> int:
    """The smallest ``N = 2^a 3^b 5^c`` with ``N > 4 H``: samples per period that make :func:`periodic_powers` exact.

    A product of two signals with harmonics up to H is a trigonometric polynomial
    of degree <= 2H and its square of degree <= 4H; the mean over one period of a
    trigonometric polynomial of degree D is exactly the mean of N > D equally
    spaced samples (the aliases of e^{i m theta}, 0 < |m| <= D, sum to zero).

    Examples
    --------
    >>> sample_count(1), sample_count(100)
    (5, 405)
    """
    n = 4 * int(harmonics) + 1
    while True:
        m = n
        for p in (2, 3, 5):
            while m % p == 0:
                m //= p
        if m == 1:
            return n
        n += 1


def periodic_samples(X, k, N: int, *, mean=None):
    """Samples over one period of ``x(theta) = mean + sum_k Im(X_k e^{i k theta})`` at ``theta_n = 2 pi n / N``.

    Parameters
    ----------
    X : array_like, shape (..., H, n), complex
        Harmonic amplitudes (the harmonic axis second to last).
    k : array_like, shape (H,), int
        Harmonic numbers, 1 <= k < N / 2.
    N : int
        Number of samples.
    mean : array_like, shape (..., n), optional
        Constant part.

    Returns
    -------
    ndarray, shape (..., N, n), real

    Examples
    --------
    >>> x = periodic_samples(np.array([[2.0 + 1.0j]]), [1], 4)
    >>> np.round(x[:, 0], 12).tolist()     # 2 sin(theta) + cos(theta)
    [1.0, 2.0, -1.0, -2.0]
    """
    X = np.asarray(X)
    k = np.asarray(k, dtype=int)
    spec = np.zeros(X.shape[:-2] + (N // 2 + 1, X.shape[-1]), dtype=complex)
    spec[..., k, :] = (-0.5j * N) * X                 # Im(X e^{ik theta}) = Re(-i X e^{ik theta})
    if mean is not None:
        spec[..., 0, :] = N * np.asarray(mean)
    return np.fft.irfft(spec, n=N, axis=-2)


def periodic_powers(Z, omega, m, Cd, Kd, *, static=None):
    """RMS over one period of the paper's three powers under a multi-harmonic response, exact.

    ``z_j(t) = z0_j + sum_k Im(Z_kj e^{i w_k t})`` with ``w_k = k w0``, ``v = z'``,
    ``a = z''``; the powers are ``P_I = m_j a_j v_j``, ``P_L = C_jj v_j^2`` and
    ``P_E = K_jj z_j v_j`` (eq. 4.2-4.7). Each product is a trigonometric polynomial
    of degree <= 2H and its square of degree <= 4H, so ``sqrt(mean(P^2))`` from the
    ``N = sample_count(H)`` samples of :func:`periodic_samples` is exact up to
    rounding (H, the number of harmonics, is the only truncation).

    Parameters
    ----------
    Z : array_like, shape (..., H, n), complex
        Displacement amplitudes of the harmonics [m].
    omega : tuple (w0, k)
        Fundamental angular frequency w0 [rad/s] and the harmonic numbers k (H,).
    m, Cd, Kd : array_like, shape (..., n)
        Diagonals of M [kg], C [N s/m] and K [N/m].
    static : array_like, shape (..., n), optional
        Static deflection ``z0`` [m] (from a mean force); only the elasticity sees it.

    Returns
    -------
    dict of str to ndarray, shape (..., n)
        RMS power of inertia, loss, elasticity [W].

    Examples
    --------
    One harmonic gives the closed form of :func:`steady_powers`:

    >>> Z, w = np.array([[3e-4 - 2e-4j]]), 7.0
    >>> p = periodic_powers(Z, (w, [1]), [2.0], [4.0], [100.0])
    >>> q = steady_powers(Z[0], w, [2.0], [4.0], [100.0])
    >>> all(np.allclose(p[k], q[k], rtol=1e-14, atol=0) for k in KINDS)
    True
    """
    w0, k = omega
    k = np.asarray(k, dtype=int)
    Z = np.asarray(Z)
    wk = float(w0) * k[:, None]
    N = sample_count(int(k.max()))
    z = periodic_samples(Z, k, N, mean=static)
    v = periodic_samples(1j * wk * Z, k, N)
    a = periodic_samples(-np.square(wk) * Z, k, N)

    def rms(x, y):
        p = x * y
        return np.sqrt(np.mean(np.square(p, out=p), axis=-2))

    m, Cd, Kd = (np.asarray(x, dtype=float) for x in (m, Cd, Kd))
    return {"inertia": m * rms(a, v), "loss": Cd * rms(v, v.copy()), "elasticity": Kd * rms(z, v)}


def periodic_mean(X, Y):
    """Mean over one period of ``x y`` for multi-harmonic ``x``, ``y`` (same harmonics): ``sum_k Re(X_k conj(Y_k)) / 2``.

    Products of different harmonics average to zero. Shapes: (..., H, ...) with
    the harmonic axis ``-2``; returns (..., n).

    Examples
    --------
    >>> float(periodic_mean(np.array([[1.0], [2j]]), np.array([[3.0], [1j]]))[0])
    2.5
    """
    return np.sum(product_mean(np.asarray(X), np.asarray(Y)), axis=-2)


def gaussian_powers(Ezz, Evv, Eaa, m, Cd, Kd):
    """RMS of the paper's three powers under stationary zero-mean Gaussian motion (:doc:`/guide/excitations`).

    For jointly Gaussian zero-mean x, y: ``E[(xy)^2] = E[x^2] E[y^2] + 2 E[xy]^2``
    (Isserlis). Stationarity gives ``E[z v] = E[a v] = 0`` (``d/dt E[z^2] = 2 E[z v]``),
    and ``E[v^4] = 3 E[v^2]^2``, so

        RMS(m a v) = m sqrt(E[a^2] E[v^2]),   RMS(c v^2) = sqrt(3) c E[v^2],
        RMS(k z v) = k sqrt(E[z^2] E[v^2]).

    For the same variance these are sqrt(2) times the sine's RMS (a sine has
    ``RMS(xy)^2 = |X|^2 |Y|^2 / 8`` in quadrature, i.e. ``E[x^2] E[y^2] / 2``).

    Parameters
    ----------
    Ezz, Evv, Eaa : array_like, shape (..., n)
        Mean squares of displacement [m^2], velocity [m^2/s^2] and acceleration [m^2/s^4].
    m, Cd, Kd : array_like, shape (..., n)
        Diagonals of M, C, K.

    Returns
    -------
    dict of str to ndarray, shape (..., n)

    Examples
    --------
    >>> p = gaussian_powers([1.0], [4.0], [9.0], [2.0], [1.0], [10.0])
    >>> [round(float(p[k][0]), 6) for k in KINDS]
    [12.0, 6.928203, 20.0]
    """
    Ezz, Evv, Eaa, m, Cd, Kd = (np.asarray(x, dtype=float) for x in (Ezz, Evv, Eaa, m, Cd, Kd))
    return {"inertia": m * np.sqrt(Eaa * Evv), "loss": _SQRT3 * Cd * Evv, "elasticity": Kd * np.sqrt(Ezz * Evv)}
