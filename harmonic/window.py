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

The eigen-decomposition is accurate while the eigenvector matrix is well
conditioned; for nearly repeated eigenvalues its condition number grows and the
result loses about ``log10(cond(V))`` digits. :func:`window_powers` reports that
loss in its ``cond`` output and callers may check it.
"""

from __future__ import annotations

import numpy as np

from .power import KINDS
from .solve import displacement

__all__ = ["phi", "exponential_sums", "window_powers"]

#: Batch elements per chunk: bounds the (chunk, P, P) pair tensor.
CHUNK = 512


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
    cond : ndarray, shape (B,)
        Condition number of the eigenvector matrix.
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
    cond = np.linalg.cond(V)
    s = np.concatenate([1j * omega[:, None], -1j * omega[:, None], lam], axis=1)
    zs = Z / 2j
    a = np.concatenate([zs[:, :, None], np.conj(zs)[:, :, None], V[:, :n, :] * w[:, None, :]], axis=2)
    return s, a, Z, cond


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
        also ``"inertia_mean"`` etc. [W]; and ``"cond"`` (...,), the condition
        number of the eigenvector matrix.

    Examples
    --------
    A long window tends to the steady state (here within 1 %):

    >>> from harmonic.power import steady_powers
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
    out["cond"] = np.empty(size)
    orders = {"inertia": (m, 2, 1), "loss": (Cd, 1, 1), "elasticity": (Kd, 0, 1)}
    for lo in range(0, size, CHUNK):
        sl = slice(lo, lo + CHUNK)
        s, a, _, cond = exponential_sums(m[sl], C[sl], K[sl], omega[sl], force[sl])
        out["cond"][sl] = cond
        sig = s[:, I] + s[:, J]                                     # (b, P)
        Tb = T[sl][:, None]
        Phi = phi((sig[:, :, None] + sig[:, None, :]) * Tb[:, :, None])   # (b, P, P)
        phi1 = phi(sig * Tb)                                        # (b, P)
        for kind, (coef, p, q) in orders.items():
            u = coef[sl][:, :, None] * a * s[:, None, :] ** p        # (b, n, N)
            v = a * s[:, None, :] ** q
            cpair = 0.5 * pair_weight * (u[:, :, I] * v[:, :, J] + u[:, :, J] * v[:, :, I])   # (b, n, P)
            ms = np.einsum("bjp,bpq,bjq->bj", cpair, Phi, cpair).real
            out[kind][sl] = np.sqrt(np.maximum(ms, 0.0))
            if return_mean:
                out[f"{kind}_mean"][sl] = np.einsum("bjp,bp->bj", cpair, phi1).real
    return {k: v.reshape(shape + v.shape[1:]) for k, v in out.items()}
