"""Biodynamic quantities from the complex amplitudes: arrays in, arrays out.

Conventions (DESIGN sections 2 and 7): a sine force ``F0 sin(wt) = Im(F0 e^{iwt})``
acts on the drive point d; every signal is ``x(t) = Im(X e^{iwt})``. ``H`` is the
displacement response to a unit force amplitude on d, ``(K - w^2 M + i w C) H = e_d``
(eq. 3.1, 3.2), so ``Z = F0 H``, ``V = i w Z`` and ``A = -w^2 Z``.

- mechanical impedance at the drive point ``Z_m = F / V_d = 1 / (i w H_d)`` [N s/m];
- apparent mass ``F / A_d = -1 / (w^2 H_d)`` [kg];
- transmissibility of point j ``V_j / V_d = H_j / H_d`` [1];
- input power, time mean, ``<F z'_d> = Re(F0 conj(i w Z_d)) / 2 = -F0^2 w Im(H_d) / 2`` [W]
  (mean of two same-frequency harmonics, ``Re(X conj(Y)) / 2``);
- power absorbed by the damper of element e between a and b (or a and the ground),
  time mean, ``c_e w^2 |Z_a - Z_b|^2 / 2`` [W]: the vibration power absorption (VPA);
  summed over the elements it equals the input power exactly (springs and masses
  store energy, they do not dissipate it, over a period);
- prescribed drive-point acceleration amplitude A: the force amplitude that makes
  ``|A_d| = A`` is ``F0(w) = A / |w^2 H_d|`` (linear, single input), and every power
  scales with ``F0^2``.

Shapes: ``H`` is ``(..., F, n)`` (leading batch axes, frequency, point), ``omega``
broadcasts against ``(..., F)``; element arrays are ``(..., F, e)``.
"""

from __future__ import annotations

import numpy as np

from .engine.steady import displacement

__all__ = ["unit_response", "impedance", "apparent_mass", "transmissibility", "input_power",
           "absorbed_power", "force_for_acceleration"]


def unit_response(m, C, K, omega, drive: int):
    """Displacement amplitudes ``H`` for a unit force amplitude on the drive point.

    Parameters
    ----------
    m : array_like, shape (..., n)
        Diagonal of the mass matrix [kg] (tool mass included).
    C, K : array_like, shape (..., n, n)
        Damping [N s/m] and stiffness [N/m] matrices.
    omega : array_like, shape (F,)
        Angular frequencies [rad/s], > 0.
    drive : int
        0-based index of the drive point.

    Returns
    -------
    H : ndarray, shape (..., F, n), complex [m/N]

    Examples
    --------
    One mass on a spring and damper: ``H = 1 / (k - w^2 m + i w c)``.

    >>> H = unit_response([2.0], [[3.0]], [[50.0]], np.array([4.0]), 0)
    >>> bool(np.isclose(H[0, 0], 1.0 / (50.0 - 32.0 + 12.0j)))
    True
    """
    m = np.asarray(m, dtype=float)
    C, K = np.asarray(C, dtype=float), np.asarray(K, dtype=float)
    omega = np.asarray(omega, dtype=float)
    unit = np.zeros(m.shape[-1])
    unit[drive] = 1.0
    return displacement(m[..., None, :], C[..., None, :, :], K[..., None, :, :], omega, unit)


def impedance(H_drive, omega):
    """Driving-point mechanical impedance ``F / V_d = 1 / (i w H_d)`` [N s/m], complex, shape of ``H_drive``.

    Examples
    --------
    A mass alone (``H = -1 / (w^2 m)``) has the impedance ``i w m``:

    >>> w = 10.0
    >>> bool(np.isclose(impedance(-1.0 / (w**2 * 2.0), w), 20j))
    True
    """
    return 1.0 / (1j * np.asarray(omega) * np.asarray(H_drive))


def apparent_mass(H_drive, omega):
    """Apparent mass ``F / A_d = -1 / (w^2 H_d)`` [kg], complex, shape of ``H_drive``.

    Examples
    --------
    >>> w = 10.0
    >>> bool(np.isclose(apparent_mass(-1.0 / (w**2 * 2.0), w), 2.0))
    True
    """
    return -1.0 / (np.square(np.asarray(omega)) * np.asarray(H_drive))


def transmissibility(H, drive: int):
    """Velocity transmissibility ``V_j / V_d = H_j / H_d`` (..., F, n) [1], complex."""
    H = np.asarray(H)
    return H / H[..., drive : drive + 1]


def input_power(H_drive, omega, amplitude=1.0):
    """Time-mean input power ``<F z'_d> = -F0^2 w Im(H_d) / 2`` [W] for force amplitude ``F0``.

    ``amplitude`` broadcasts against ``H_drive`` (a force amplitude per frequency
    for a prescribed acceleration). Shape: that of ``H_drive``.

    Examples
    --------
    A damper c alone, ``H = 1 / (i w c)``, absorbs ``F0^2 / (2 c)``:

    >>> float(input_power(1.0 / (1j * 5.0 * 4.0), 5.0, amplitude=2.0))
    0.5
    """
    return -0.5 * np.square(amplitude) * np.asarray(omega) * np.imag(H_drive)


def absorbed_power(Z, omega, c, incidence):
    """Time-mean power dissipated in each element's damper, ``c_e w^2 |Z_a - Z_b|^2 / 2`` [W].

    Parameters
    ----------
    Z : array_like, shape (..., F, n), complex
        Displacement amplitudes [m] (``F0 H``).
    omega : array_like, shape (F,) or broadcasting against (..., F)
        Angular frequencies [rad/s].
    c : array_like, shape (..., e) or (e,)
        Damping coefficients of the elements [N s/m].
    incidence : ndarray, shape (e, n)
        Signed incidence matrix (:meth:`harmonic.Model.incidence`): row e is +1 and
        -1 at its two ends (one entry for an element to the ground).

    Returns
    -------
    ndarray, shape (..., F, e)

    Examples
    --------
    One damper to the ground, ``Z = 1e-3``, ``w = 10``, ``c = 4``: ``4 * 100 * 1e-6 / 2``.

    >>> float(absorbed_power(np.array([[1e-3 + 0j]]), np.array([10.0]), [4.0], np.array([[1.0]]))[0, 0])
    0.0002
    """
    dZ = np.asarray(Z) @ np.asarray(incidence, dtype=float).T         # Z_a - Z_b per element
    w = np.asarray(omega, dtype=float)[..., None]
    c = np.asarray(c, dtype=float)[..., None, :]
    return 0.5 * c * np.square(w) * (np.square(dZ.real) + np.square(dZ.imag))


def force_for_acceleration(H_drive, omega, acceleration):
    """Force amplitude ``F0(w) = A / |w^2 H_d|`` [N] that gives the drive point the acceleration amplitude A.

    Examples
    --------
    A free mass of 2 kg needs ``F0 = 2 A``:

    >>> w = 10.0
    >>> float(force_for_acceleration(-1.0 / (w**2 * 2.0), w, 9.81))
    19.62
    """
    return np.asarray(acceleration, dtype=float) / np.abs(np.square(np.asarray(omega)) * np.asarray(H_drive))
