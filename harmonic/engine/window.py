"""RMS powers over a window [0, T] of the response from rest, in closed form.

This is the paper's protocol (section 4): the equations of motion are started
from rest, ``z(0) = z'(0) = 0``, and the RMS of each power product is taken over
``[0, T]`` (T = 300 s in the paper).

Derivation
----------
The response from rest is the periodic response plus a free transient,

    z(t) = Im(Z e^{iwt}) + z_tr(t),   x_tr(t) = V e^{Lt} V^{-1} x_tr(0),

with the state ``x = [z; z']``, ``A = [[0, I], [-M^{-1}K, -M^{-1}C]] = V L V^{-1}``
(eigenvalues ``l_1..l_2n``) and ``x_tr(0) = -[Im Z; w Re Z]`` so that the sum
starts from rest. Each coordinate is therefore a finite sum of exponentials

    z_j(t) = sum_k a_jk e^{s_k t},   s = (iw, -iw, l_1, ..., l_2n),

with ``a_j = (Z_j/2i, conj(Z_j/2i), V_jk (V^{-1} x_tr(0))_k)``, and its
derivatives carry factors ``s_k``, ``s_k^2``. A power product
``p = alpha * z_j^(a) z_j^(b)`` is a sum over the pairs (k <= l) of exponentials
``c_kl e^{(s_k+s_l) t}``, and ``p^2`` a sum over pairs of pairs, so

    mean_{[0,T]} p^2 = sum_{P,Q} c_P c_Q phi((sigma_P + sigma_Q) T),
    phi(x) = (e^x - 1) / x,  phi(0) = 1,

exactly, where ``sigma_P = s_k + s_l``. ``phi`` is evaluated through ``expm1`` with
the real and imaginary parts split (no cancellation near 0) and tends to
``-1/x`` for large negative real parts, so T may range from a few periods to
10^6 s and beyond with full accuracy. The mean of p is ``sum_P c_P phi(sigma_P T)``.

Accuracy guard
--------------
The rounding error of the quadratic form is bounded by
``eps * sum_{P,Q} |c_P| |phi_PQ| |c_Q|``; where that bound divided by the result
exceeds :data:`TOLERANCE` (nearly repeated eigenvalues, where the modal
coefficients grow like 1/separation and cancel; a point cut off from the drive,
whose exact power is 0), the batch element is recomputed by
:func:`quadrature_window`: the response from rest evaluated with the matrix
exponential (no eigenvectors) at Gauss-Legendre nodes over ``[0, t1]``, until the
transient has decayed below ``e^-50``, plus the steady tail ``[t1, T]`` in closed
form. Both are exact to rounding; the second is slower and used only where needed.
"""

from __future__ import annotations

import numpy as np

from .products import KINDS
from .steady import displacement

__all__ = ["phi", "exponential_sums", "window_powers", "quadrature_window", "TOLERANCE"]

#: Batch elements per chunk: bounds the (chunk, P, P) pair tensor.
CHUNK = 512

#: Largest accepted rounding-error bound (relative) of the exponential-sum result.
TOLERANCE = 1e-11

_EPS = np.finfo(float).eps
#: product -> (which diagonal, derivative orders of the two factors)
_ORDERS = {"inertia": ("m", 2, 1), "loss": ("C", 1, 1), "elasticity": ("K", 0, 1)}


def phi(x):
    """``(e^x - 1)/x`` for complex x, accurate near 0; ``phi(0) = 1``.

    Examples
    --------
    >>> x = np.array([2e-9j, -1e4 + 0j])
    >>> bool(np.allclose(phi(x), [1 + x[0] / 2, -1 / x[1]], rtol=1e-15, atol=0))   # 1 + x/2 near 0, -1/x far
    True
    >>> float(phi(np.array(0j)).real)
    1.0
    """
    x = np.asarray(x, dtype=complex)
    re, im = x.real, x.imag
    em1 = np.expm1(re) * np.cos(im) - 2.0 * np.sin(0.5 * im) ** 2 + 1j * np.exp(re) * np.sin(im)
    zero = x == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        out = em1 / np.where(zero, 1.0, x)
    return np.where(zero, 1.0 + 0j, out)


def exponential_sums(m, C, K, omega, force):
    """The response from rest as sums of exponentials.

    Parameters
    ----------
    m : ndarray, shape (B, n)
    C, K : ndarray, shape (B, n, n)
    omega : ndarray, shape (B,)
    force : ndarray, shape (B, n)

    Returns
    -------
    s : ndarray, shape (B, N), complex
        Exponents ``(iw, -iw, l_1..l_2n)``, N = 2n + 2 [1/s].
    a : ndarray, shape (B, n, N), complex
        Coefficients: ``z_j(t) = sum_k a[j, k] exp(s_k t)`` [m].
    Z : ndarray, shape (B, n), complex
        Steady-state amplitudes [m].
    """
    B, n = m.shape
    Z = displacement(m, C, K, omega, force)
    minv = 1.0 / m
    A = np.zeros((B, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -minv[:, :, None] * K
    A[:, n:, n:] = -minv[:, :, None] * C
    lam, V = np.linalg.eig(A)
    x0 = -np.concatenate([Z.imag, omega[:, None] * Z.real], axis=1).astype(complex)
    w = np.linalg.solve(V, x0[..., None])[..., 0]
    s = np.concatenate([1j * omega[:, None], -1j * omega[:, None], lam], axis=1)
    zs = Z / 2j
    a = np.concatenate([zs[:, :, None], np.conj(zs)[:, :, None], V[:, :n, :] * w[:, None, :]], axis=2)
    return s, a, Z


def window_powers(m, C, K, omega, force, T, *, return_mean: bool = False):
    """RMS powers of inertia, loss and elasticity over [0, T] from rest.

    Parameters
    ----------
    m : array_like, shape (..., n)
        Diagonal of the mass matrix [kg] (tool mass included).
    C, K : array_like, shape (..., n, n)
        Damping [N s/m] and stiffness [N/m] matrices.
    omega : array_like, shape (...)
        Angular frequency of the sine force [rad/s].
    force : array_like, shape (..., n)
        Force amplitude on each point [N].
    T : array_like, shape (...)
        Window length [s], > 0.
    return_mean : bool, keyword-only
        Also return the means of the products over the window.

    Returns
    -------
    dict of str to ndarray, shape (..., n)
        ``"inertia"``, ``"loss"``, ``"elasticity"`` RMS [W]; with ``return_mean``
        also ``"inertia_mean"`` etc. [W]; ``"displacement"`` (..., n), the
        steady-state amplitudes Z [m] solved on the way; and ``"recomputed"``
        (...,), True where the accuracy guard sent the element to
        :func:`quadrature_window`.

    Examples
    --------
    A long window tends to the steady state (here within 1 %):

    >>> from harmonic.engine.products import steady_powers
    >>> m, C, K, w, f = np.array([2.0]), np.array([[4.0]]), np.array([[800.0]]), 30.0, np.array([1.0])
    >>> p = window_powers(m, C, K, w, f, 1e4)
    >>> Z = displacement(m, C, K, w, f)
    >>> bool(np.isclose(p["loss"], steady_powers(Z, w, m, [4.0], [800.0])["loss"], rtol=1e-2))
    True
    """
    m = np.asarray(m, dtype=float)
    C = np.asarray(C, dtype=float)
    K = np.asarray(K, dtype=float)
    n = m.shape[-1]
    omega, force, T = (np.asarray(x, dtype=float) for x in (omega, force, T))
    shape = np.broadcast_shapes(m.shape[:-1], C.shape[:-2], K.shape[:-2], omega.shape,
                                force.shape[:-1], T.shape)
    size = int(np.prod(shape, dtype=np.int64))

    def flat(x, tail):
        return np.broadcast_to(x, shape + tail).reshape((size,) + tail)

    m, C, K = flat(m, (n,)), flat(C, (n, n)), flat(K, (n, n))
    omega, force, T = flat(omega, ()), flat(force, (n,)), flat(T, ())
    Cd, Kd = np.diagonal(C, axis1=1, axis2=2), np.diagonal(K, axis1=1, axis2=2)
    N = 2 * n + 2
    I, J = np.triu_indices(N)
    pair_weight = np.where(I == J, 1.0, 2.0)   # c_kl e^{..} + c_lk e^{..} for k < l (symmetrised)
    keys = list(KINDS) + ([f"{k}_mean" for k in KINDS] if return_mean else [])
    out = {k: np.empty((size, n)) for k in keys}
    out["displacement"] = np.empty((size, n), dtype=complex)
    redo = np.zeros(size, dtype=bool)
    for lo in range(0, size, CHUNK):
        sl = slice(lo, lo + CHUNK)
        s, a, out["displacement"][sl] = exponential_sums(m[sl], C[sl], K[sl], omega[sl], force[sl])
        sig = s[:, I] + s[:, J]                                     # (b, P)
        Tb = T[sl][:, None, None]
        Phi = phi((sig[:, :, None] + sig[:, None, :]) * Tb)         # (b, P, P)
        # the three products of every point stacked: (b, 3n, P) pair coefficients
        s1, s2 = s[:, None, :], s[:, None, :] ** 2
        u = np.concatenate([m[sl][:, :, None] * a * s2, Cd[sl][:, :, None] * a * s1,
                            Kd[sl][:, :, None] * a], axis=1)
        v = np.concatenate([a * s1, a * s1, a * s1], axis=1)
        cpair = 0.5 * pair_weight * (u[:, :, I] * v[:, :, J] + u[:, :, J] * v[:, :, I])
        ms = np.einsum("bjp,bjp->bj", cpair @ Phi, cpair).real      # mean of p^2 (module docstring)
        ac = np.abs(cpair)
        bound = _EPS * np.einsum("bjp,bjp->bj", ac @ np.abs(Phi), ac)  # rounding-error bound of ms
        with np.errstate(invalid="ignore"):
            redo[sl] = ~np.all(bound <= TOLERANCE * ms, axis=1)
        rms = np.sqrt(np.maximum(ms, 0.0))
        if return_mean:
            mean = np.einsum("bjp,bp->bj", cpair, phi(sig * Tb[:, :, 0])).real
        for i, kind in enumerate(KINDS):
            out[kind][sl] = rms[:, i * n:(i + 1) * n]
            if return_mean:
                out[f"{kind}_mean"][sl] = mean[:, i * n:(i + 1) * n]
    for b in np.flatnonzero(redo):
        exact = quadrature_window(m[b], C[b], K[b], omega[b], force[b], T[b], return_mean=return_mean)
        for key, value in exact.items():
            out[key][b] = value
    out["recomputed"] = redo
    return {k: v.reshape(shape + v.shape[1:]) for k, v in out.items()}


def quadrature_window(m, C, K, omega, force, T, *, return_mean: bool = False, nodes: int = 16,
                      max_panels: int = 4_000_000):
    """The window measure of one system by Gauss-Legendre quadrature of the exact signal.

    The response from rest is ``x(t) = x_ss(t) + e^{At} x_tr(0)`` (module docstring);
    the transient is advanced with the matrix exponential over panels of length h,
    ``x_tr(t_p + tau_i) = e^{A tau_i} e^{A h p} x_tr(0)``, so no eigenvectors enter.
    On ``[0, t1]``, ``t1 = min(T, 50 / decay)`` (decay: the slowest modal decay rate),
    each panel carries ``nodes`` Gauss-Legendre nodes (exact for polynomials of degree
    ``2 nodes - 1``) and ``h`` keeps ``h * rate <= 4`` for the fastest rate of the
    integrand ``p^2`` (``4 max(w, |l_k|)``): the truncation error is below
    ``2^(2 nodes) / (2 nodes)! ~ 1e-26``. On ``[t1, T]`` the transient is below
    ``e^-50`` and the steady products are integrated in closed form
    (``int_{t1}^{T} e^{sigma t} dt = e^{sigma t1} (T - t1) phi(sigma (T - t1))``).

    Parameters
    ----------
    m : ndarray, shape (n,)
    C, K : ndarray, shape (n, n)
    omega, T : float
    force : ndarray, shape (n,)

    Returns
    -------
    dict of str to ndarray, shape (n,)
        As :func:`window_powers` for one element.

    Examples
    --------
    A critically damped oscillator (a repeated eigenvalue):

    >>> p = quadrature_window(np.array([1.0]), np.array([[200.0]]), np.array([[1e4]]), 62.8, np.array([1.0]), 0.5)
    >>> round(float(p["elasticity"][0]), 12)
    0.001121201532
    """
    import scipy.linalg

    n = m.size
    Z = np.linalg.solve(K - omega**2 * np.diag(m) + 1j * omega * C, force.astype(complex))
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -K / m[:, None]
    A[n:, n:] = -C / m[:, None]
    lam = np.linalg.eigvals(A)
    decay = float(np.min(-lam.real))
    t1 = float(T) if decay <= 0 else min(float(T), 50.0 / decay)
    rate = 4.0 * max(omega, float(np.max(np.abs(lam))))
    panels = max(1, int(np.ceil(t1 * rate / 4.0)))
    if panels > max_panels:
        from ..errors import HarmonicError

        raise HarmonicError(f"window: T = {T!r} s needs {panels} quadrature panels for this nearly "
                            "defective system; use a shorter window or the steady state")
    h = t1 / panels
    x_gl, w_gl = np.polynomial.legendre.leggauss(nodes)
    tau = h * (x_gl + 1.0) / 2.0
    E_tau = scipy.linalg.expm(A[None] * tau[:, None, None])              # (nodes, 2n, 2n)
    block = 1024
    step = scipy.linalg.expm(A * h)
    powers = [np.eye(2 * n)]
    for _ in range(min(block, panels) - 1):
        powers.append(step @ powers[-1])
    powers = np.stack(powers)                                               # (B, 2n, 2n)
    jump = step @ powers[-1]                                               # e^{A h B}
    x0 = -np.concatenate([Z.imag, omega * Z.real])
    diag = {"m": m, "C": np.diag(C), "K": np.diag(K)}
    sums = {kind: np.zeros(n) for kind in _ORDERS}          # int p^2 over [0, t1]
    means = {kind: np.zeros(n) for kind in _ORDERS}         # int p over [0, t1]
    x = x0
    for lo in range(0, panels, powers.shape[0]):            # blocks of panels: bounded memory
        count = min(powers.shape[0], panels - lo)
        xs = powers[:count] @ x                                             # panel starts (count, 2n)
        x = jump @ x
        xt = np.einsum("kab,pb->pka", E_tau, xs).reshape(-1, 2 * n)        # (count*nodes, 2n)
        t = ((lo + np.arange(count))[:, None] * h + tau[None, :]).ravel()
        weights = np.tile(w_gl * h / 2.0, count)
        e = np.exp(1j * omega * t)[:, None]
        z = (Z * e).imag + xt[:, :n]
        v = (1j * omega * Z * e).imag + xt[:, n:]
        acc = (force * np.sin(omega * t)[:, None] - v @ C.T - z @ K.T) / m
        signals = (z, v, acc)
        for kind, (d, p, q) in _ORDERS.items():
            prod = diag[d] * signals[p] * signals[q]
            sums[kind] += weights @ prod**2
            means[kind] += weights @ prod
    # steady tail [t1, T]: the products of the periodic parts, as sums over e^{sigma t}
    span = float(T) - t1
    s_ss = np.array([1j * omega, -1j * omega])
    a_ss = np.stack([Z / 2j, np.conj(Z / 2j)], axis=1)                     # (n, 2)
    I, J = np.triu_indices(2)
    weight = np.where(I == J, 1.0, 2.0)
    sig = s_ss[I] + s_ss[J]
    tail2 = np.exp((sig[:, None] + sig[None, :]) * t1) * span * phi((sig[:, None] + sig[None, :]) * span)
    tail1 = np.exp(sig * t1) * span * phi(sig * span)
    out = {}
    for kind, (d, p, q) in _ORDERS.items():
        u = diag[d][:, None] * a_ss * s_ss**p
        vv = a_ss * s_ss**q
        cp = 0.5 * weight * (u[:, I] * vv[:, J] + u[:, J] * vv[:, I])       # (n, P)
        sq = sums[kind] + np.einsum("jp,pq,jq->j", cp, tail2, cp).real
        out[kind] = np.sqrt(np.maximum(sq, 0.0) / T)
        if return_mean:
            out[f"{kind}_mean"] = (means[kind] + (cp @ tail1).real) / T
    return out
