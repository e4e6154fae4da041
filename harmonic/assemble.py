"""Assembly of the mass, damping and stiffness matrices over batches of parameters.

``K = B^T diag(k) B`` and ``C = B^T diag(c) B`` with the signed incidence matrix
``B`` (elements x points); the mass matrix is diagonal, the tool mass added on the
drive point (eq. 3.1, 3.2). Every parameter may carry leading batch axes
(parameter samples, variants of the same topology): the result broadcasts.
"""

from __future__ import annotations

import numpy as np

__all__ = ["assemble", "diagonals"]


def assemble(masses, k, c, incidence, *, drive: int, tool_mass=0.0):
    """Assemble the diagonal mass vector and the damping and stiffness matrices.

    Parameters
    ----------
    masses : array_like, shape (..., n)
        Body masses of the points [kg].
    k, c : array_like, shape (..., e)
        Element stiffnesses [N/m] and damping coefficients [N s/m].
    incidence : ndarray, shape (e, n)
        Signed incidence matrix (see :meth:`harmonic.Model.incidence`).
    drive : int
        0-based index of the drive point.
    tool_mass : array_like, shape (...)
        Tool mass added on the drive point [kg].

    Returns
    -------
    m : ndarray, shape (..., n)
        Diagonal of M [kg].
    C, K : ndarray, shape (..., n, n)
        Damping [N s/m] and stiffness [N/m] matrices.

    Examples
    --------
    >>> B = np.array([[-1.0, 0.0], [1.0, -1.0]])   # ground-z1, z1-z2
    >>> m, C, K = assemble([1.0, 2.0], [10.0, 20.0], [0.1, 0.2], B, drive=1, tool_mass=6.0)
    >>> m
    array([1., 8.])
    >>> K
    array([[ 30., -20.],
           [-20.,  20.]])
    """
    B = np.asarray(incidence, dtype=float)
    masses = np.asarray(masses, dtype=float)
    tool = np.asarray(tool_mass, dtype=float)
    onehot = np.zeros(B.shape[1])
    onehot[drive] = 1.0
    m = masses + tool[..., None] * onehot
    K = np.einsum("ei,...e,ej->...ij", B, np.asarray(k, dtype=float), B)
    C = np.einsum("ei,...e,ej->...ij", B, np.asarray(c, dtype=float), B)
    return m, C, K


def diagonals(C, K):
    """The diagonals ``C_jj`` and ``K_jj`` (..., n): the sums over the elements at point j."""
    return np.diagonal(C, axis1=-2, axis2=-1), np.diagonal(K, axis1=-2, axis2=-1)
