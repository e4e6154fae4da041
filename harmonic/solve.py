"""Steady-state harmonic response: the complex displacement amplitudes.

For the sine force ``F(t) = F0 sin(wt)`` on the drive point, the periodic
response is ``z(t) = Im(Z e^{iwt})`` with

    (K - w^2 M + i w C) Z = f                                   (eq. 3.1, 3.2)

where ``f`` is the real force-amplitude vector (F0 on the drive point, 0 elsewhere).
The dynamic stiffness matrix is complex symmetric; it is solved for every batch
element at once, in chunks of bounded memory, by the elementwise elimination of
:mod:`harmonic.fastsolve` (reference: batched ``np.linalg.solve``).
"""

from __future__ import annotations

import math

import numpy as np

from .fastsolve import SMALL_BATCH, as_batch, solve_symmetric

__all__ = ["dynamic_stiffness", "displacement", "reference_displacement"]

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
    elementwise symmetric elimination of :mod:`harmonic.fastsolve` (chunked,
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
