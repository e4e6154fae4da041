"""Assembly of the mass, damping and stiffness matrices over batches of parameters.

``K = B^T diag(k) B`` and ``C = B^T diag(c) B`` with the signed incidence matrix
``B`` (elements x points); the mass matrix is diagonal, the tool mass added on the
drive point (eq. 3.1, 3.2). Element e between points a and b adds ``k_e`` to
``K_aa`` and ``K_bb`` and ``-k_e`` to ``K_ab`` and ``K_ba`` (an end on the ground
adds only its diagonal term); the matrices are built by this scatter-add, in time
linear in the number of elements (plus the n x n zeros), never by the dense product.
Every parameter may carry leading batch axes (parameter samples, variants of the
same topology): the result broadcasts.
"""

from __future__ import annotations

import numpy as np

__all__ = ["assemble", "diagonals", "element_ends"]


def element_ends(incidence, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The two ends ``(a, b)`` (e,) of each element as 0-based point indices, ``-1`` for the ground.

    ``incidence`` is either the pair itself (see :meth:`harmonic.Model.ends`) or a
    signed incidence matrix (e, n) with at most one +1 and one -1 per row.

    Examples
    --------
    >>> element_ends(np.array([[-1.0, 0.0], [1.0, -1.0]]), 2)
    (array([-1,  0]), array([0, 1]))
    """
    if isinstance(incidence, tuple) and len(incidence) == 2:
        a, b = (np.asarray(x, dtype=np.intp).reshape(-1) for x in incidence)
        if a.shape != b.shape or (a.size and (max(a.max(), b.max()) >= n or min(a.min(), b.min()) < -1)):
            raise ValueError(f"element ends must be two (e,) arrays of point indices in [-1, {n}), got {a}, {b}")
        return a, b
    B = np.asarray(incidence, dtype=float)
    if B.ndim != 2 or B.shape[1] != n:
        raise ValueError(f"incidence must be (elements, {n}), got shape {B.shape}")
    plus, minus = B == 1.0, B == -1.0
    if not (np.all((plus | minus) | (B == 0.0)) and np.all(plus.sum(1) <= 1) and np.all(minus.sum(1) <= 1)):
        raise ValueError("incidence rows must hold at most one +1 and one -1")
    a = np.where(plus.any(1), plus.argmax(1), -1)
    b = np.where(minus.any(1), minus.argmax(1), -1)
    return a, b


def _scatter(values, a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """``B^T diag(values) B`` (..., n, n) by scatter-add over the elements, in element order."""
    values = np.asarray(values, dtype=float)
    batch, e = values.shape[:-1], values.shape[-1]
    if e != a.size:
        raise ValueError(f"{e} element values for {a.size} elements")
    # per element: (a, a) +, (b, b) +, (a, b) -, (b, a) - ; dropped where an end is the ground
    rows = np.stack([a, b, a, b], axis=1)
    cols = np.stack([a, b, b, a], axis=1)
    sign = np.array([1.0, 1.0, -1.0, -1.0])
    keep = (rows >= 0) & (cols >= 0)
    element = np.broadcast_to(np.arange(e)[:, None], keep.shape)[keep]
    index = (rows * n + cols)[keep]
    weight = np.broadcast_to(sign, keep.shape)[keep]
    flat = values.reshape(-1, e)
    count = flat.shape[0]
    where = (np.arange(count)[:, None] * (n * n) + index[None, :]).ravel()
    out = np.bincount(where, weights=(flat[:, element] * weight).ravel(), minlength=count * n * n)
    return out.reshape(*batch, n, n)


def assemble(masses, k, c, incidence, *, drive: int, tool_mass=0.0):
    """Assemble the diagonal mass vector and the damping and stiffness matrices.

    Parameters
    ----------
    masses : array_like, shape (..., n)
        Body masses of the points [kg].
    k, c : array_like, shape (..., e)
        Element stiffnesses [N/m] and damping coefficients [N s/m].
    incidence : ndarray (e, n), or tuple of two (e,) int arrays
        Signed incidence matrix (see :meth:`harmonic.Model.incidence`), or the
        element ends ``(a, b)`` with ``-1`` for the ground (:meth:`harmonic.Model.ends`,
        the linear-time form).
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
    >>> K2 = assemble([1.0, 2.0], [[10.0, 20.0], [1.0, 2.0]], [0.1, 0.2], ([-1, 0], [0, 1]), drive=1)[2]
    >>> K2.shape, float(K2[1, 0, 0])
    ((2, 2, 2), 3.0)
    """
    masses = np.asarray(masses, dtype=float)
    n = masses.shape[-1]
    a, b = element_ends(incidence, n)
    tool = np.asarray(tool_mass, dtype=float)
    onehot = np.zeros(n)
    onehot[drive] = 1.0
    m = masses + tool[..., None] * onehot
    K = _scatter(k, a, b, n)
    C = _scatter(c, a, b, n)
    return m, C, K


def diagonals(C, K):
    """The diagonals ``C_jj`` and ``K_jj`` (..., n): the sums over the elements at point j."""
    return np.diagonal(C, axis1=-2, axis2=-1), np.diagonal(K, axis1=-2, axis2=-1)
