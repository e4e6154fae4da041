"""The window from rest under a periodic force: integrals over [0, T] of the powers, exact to rounding.

The system is written in first-order form ``x' = A x + b F(t)``, ``x = [z, v, x_w]``
(displacements, velocities and the states of an optional output filter driven
by the drive-point acceleration, e.g. the Wh weighting), started at rest,
``x(0) = 0``, under ``F(t) = F_mean + sum_k Im(F_k e^{i k w0 t})``. Its response is

    x(t) = x_s(t) + e^{A t} x_t0,      x_s(t) = x_0 + sum_k Im(X_k e^{i k w0 t}),   x_t0 = -x_s(0),

with ``X_k = (i k w0 I - A)^{-1} b F_k`` and ``x_0 = -A^{-1} b F_mean``: the periodic
response plus the free decay that cancels it at t = 0 (:doc:`/guide/window`: a finite
sum of exponentials). On period p, ``t = p P + tau``, ``e^{A t} x_t0 = e^{A tau}
Phi^p x_t0`` with ``Phi = e^{A P}``. Every integrand (a power's square, the
input power, an element's dissipation, an acceleration's square) is a finite sum
of exponentials ``e^{(i m w0 + mu) t}``, an entire function, so the
Gauss-Legendre rule with ``N`` nodes per period (``N`` above the number of
oscillations of the fastest term, :func:`nodes_per_period`) integrates it to
rounding. Periods after the transient has decayed below 1e-17 of the periodic
amplitude of every state contribute exactly the periodic integral (counted, not
computed); the last partial period gets its own rule. Matrix exponentials by
``scipy.linalg.expm`` (no eigen-decomposition: nearly repeated eigenvalues are
harmless).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["window_integrals", "nodes_per_period"]

_TINY = 1e-17
_BLOCK = 64


#: Gauss-Legendre nodes per piece of a period; each piece holds at most :data:`CYCLES` oscillations.
NODES = 48
CYCLES = 8.0
_GX, _GW = np.polynomial.legendre.leggauss(NODES)


def nodes_per_period(harmonics: int, A: np.ndarray, w0: float, *, after: float = 0.0) -> int:
    """Nodes per period of the composite rule: the squares hold frequencies up to ``4 H w0 + 4 max|lambda|``.

    The period is cut into pieces of at most :data:`CYCLES` oscillations of the
    fastest term, each with the :data:`NODES`-point Gauss-Legendre rule (exact to
    rounding there: 48 nodes integrate an oscillation of 8 cycles to ~1e-17).
    ``after``: count only the eigenvalues whose terms are still above 1e-17 at
    that time (``Re(lambda) after > -39``; the fast filter poles die in the first period).

    Examples
    --------
    >>> nodes_per_period(1, -np.eye(2), 2 * np.pi)
    48
    """
    lam = np.linalg.eigvals(A) if A.size else np.zeros(1)
    lam = lam[lam.real * after > -39.0]
    cycles = 4 * harmonics + 4 * (np.abs(lam).max() if lam.size else 0.0) / w0
    return NODES * int(math.ceil(cycles / CYCLES))


def _steady_at(tau, X, k, w0, x0):
    """``x_s(tau)`` (N, s): ``x0 + sum_k Im(X_k e^{i k w0 tau})``."""
    return np.imag(np.exp(1j * w0 * np.outer(tau, k)) @ X) + x0


def window_integrals(A, b, integrand, w0: float, k, F, mean: float, T: float):
    """``int_0^T g(t) dt`` of the integrands ``g`` of the response from rest, (q,).

    Parameters
    ----------
    A : ndarray, shape (s, s)
        State matrix (stable).
    b : ndarray, shape (s,)
        Input vector of the force.
    integrand : callable
        ``integrand(x, force)`` with ``x`` (M, s) states and ``force`` (M,) force
        values returns (M, q) integrand values.
    w0 : float
        Fundamental angular frequency [rad/s].
    k : ndarray, shape (H,)
        Harmonic numbers.
    F : ndarray, shape (H,), complex
        Force harmonics (``F(t) = mean + sum Im(F_k e^{i k w0 t})``).
    mean : float
        Constant force (applied from t = 0).
    T : float
        Window [s], > 0.

    Returns
    -------
    ndarray, shape (q,)

    Examples
    --------
    One mass on a spring and damper under a sine from rest, the integral of ``z^2``
    against a brute-force quadrature of the explicit solution:

    >>> from scipy.integrate import quad
    >>> m, c, k_ = 2.0, 3.0, 800.0
    >>> A = np.array([[0.0, 1.0], [-k_ / m, -c / m]]); b = np.array([0.0, 1.0 / m])
    >>> I = window_integrals(A, b, lambda x, f: x[:, :1] ** 2, 30.0, np.array([1]), np.array([5.0 + 0j]), 0.0, 1.3)
    >>> from scipy.integrate import solve_ivp
    >>> s = solve_ivp(lambda t, y: [y[1], (5 * np.sin(30 * t) - c * y[1] - k_ * y[0]) / m, y[0] ** 2],
    ...               (0, 1.3), [0, 0, 0], rtol=1e-12, atol=1e-16, method="DOP853")
    >>> bool(abs(I[0] / s.y[2, -1] - 1) < 1e-8)
    True
    """
    from scipy.linalg import expm, matrix_balance

    A, b = np.asarray(A, dtype=float), np.asarray(b, dtype=float)
    k = np.asarray(k, dtype=int)
    F = np.asarray(F, dtype=complex)
    s = A.shape[0]
    P = 2.0 * np.pi / w0
    eye = np.eye(s)
    X = np.linalg.solve(1j * w0 * k[:, None, None] * eye - A, np.broadcast_to(b, (k.size, s))[..., None])[..., 0]
    X = X * F[:, None]                                              # (H, s)
    x0 = -np.linalg.solve(A, b) * mean if mean else np.zeros(s)
    xt0 = -(_steady_at(np.zeros(1), X, k, w0, x0)[0])
    first = nodes_per_period(int(k.max()), A, w0) // NODES              # pieces in the first period
    later = nodes_per_period(int(k.max()), A, w0, after=P) // NODES     # and once the fast poles are gone

    def force_at(tau):
        return mean + np.imag(np.exp(1j * w0 * np.outer(tau, k)) @ F)

    def rule(length, pieces):
        """Composite Gauss-Legendre on [0, length]: nodes (N,), weights (N,), e^{A tau} (N, s, s)."""
        h = length / pieces
        inner = 0.5 * h * (_GX + 1.0)
        tau = (np.arange(pieces)[:, None] * h + inner).ravel()
        Ei = exp_at(inner)                                          # NODES exponentials, then e^{A h}^j
        step, E, acc = expm(A * h), np.empty((pieces, NODES, s, s)), np.eye(s)
        for j in range(pieces):
            E[j] = acc @ Ei
            acc = step @ acc
        return tau, np.tile(0.5 * h * _GW, pieces), E.reshape(-1, s, s)

    def period(tau, wts, E, ys):
        """Integrals over periods starting with transient states ys (B, s)."""
        xs = _steady_at(tau, X, k, w0, x0)
        x = xs[None] + np.einsum("nij,pj->pni", E, ys)               # (B, N, s)
        g = integrand(x.reshape(-1, s), np.tile(force_at(tau), ys.shape[0])).reshape(ys.shape[0], tau.size, -1)
        return np.einsum("n,pnq->q", wts, g)

    Ab, Tb = matrix_balance(A)                                      # A = Tb Ab Tb^-1 (exact power-of-2 scaling)
    lam, V = np.linalg.eig(Ab)
    well = np.linalg.cond(V) < 1e4                                  # modal form accurate to ~1e-12, else expm
    if well:
        left, right = Tb @ V, np.linalg.solve(V, np.linalg.inv(Tb))

    def exp_at(t):
        if well:
            return np.real(np.einsum("ij,nj,jk->nik", left, np.exp(np.outer(t, lam)), right))
        return expm(A[None] * t[:, None, None])

    Phi = expm(A * P)
    full = int(math.floor(T / P * (1 + 1e-14)))
    rest = T - full * P
    tau, wts, E = rule(P, later)
    xs = _steady_at(tau, X, k, w0, x0)
    periodic = wts @ integrand(xs, force_at(tau))                   # (q,) one period of the periodic response
    scale = np.abs(xs).max(axis=0) + 1e-300
    total = np.zeros_like(periodic)
    y = xt0.copy()
    p = 0
    if full > 0:                                                    # the first period, every pole alive
        total += period(*rule(P, first), y[None])
        y = Phi @ y
        p = 1
    while p < full and np.any(np.abs(y) > _TINY * scale):           # periods with a live transient
        block = min(_BLOCK, full - p)
        ys = np.empty((block, s))
        for j in range(block):
            ys[j] = y
            y = Phi @ y
        total += period(tau, wts, E, ys)
        p += block
    total += (full - p) * periodic                                  # transient gone: periodic integrals
    if rest > 1e-15 * P:
        if p < full:                                                # the transient had decayed already
            y = np.zeros(s)
        total += period(*rule(rest, first), y[None])
    return total
