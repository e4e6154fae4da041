"""Biodynamic quantities from the complex amplitudes: arrays in, arrays out.

Conventions (:doc:`/guide/steady`, :doc:`/guide/biodynamics`): a sine force ``F0 sin(wt) = Im(F0 e^{iwt})``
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
  scales with ``F0^2``;
- the terms of row j of the energy equation (eq. 3.3, 3.4; :doc:`/guide/biodynamics`),
  :func:`row_terms`: row j of ``M z'' + C z' + K z = F`` times ``z'_j``,

      m_j z''_j z'_j + C_jj z'_j^2 + K_jj z_j z'_j
        + sum_{e = j-k} (-c_e z'_k z'_j - k_e z_k z'_j) = F_j z'_j,

  holds at every instant. Each term is a product ``x y`` of two same-frequency
  harmonics ``Im(X e^{iwt})``, ``Im(Y e^{iwt})``, so
  ``x y = Re(X conj(Y)) / 2 + Re(P e^{2iwt})`` with ``P = -X Y / 2``: its time mean,
  its 2w amplitude ``P`` and its RMS ``sqrt(mean^2 + |P|^2 / 2)`` describe it
  completely, and the row balances at every instant iff the means and the ``P``
  balance;
- body segments of the elements, :func:`element_segments`.

Shapes: ``H`` is ``(..., F, n)`` (leading batch axes, frequency, point), ``omega``
broadcasts against ``(..., F)``; element arrays are ``(..., F, e)``.
"""

from __future__ import annotations

import numpy as np

from .engine.steady import displacement

__all__ = ["THIRD_OCTAVES", "unit_response", "impedance", "apparent_mass", "transmissibility", "input_power",
           "absorbed_power", "force_for_acceleration", "element_segments", "element_ends", "row_terms",
           "term_rms", "ROW_TERMS", "EXCHANGES", "sine_quantities", "segment_sums"]

#: The terms of row j of the energy equation kept per point (``forcing`` is the right-hand side ``F_j z'_j``).
ROW_TERMS = ("inertia", "loss", "elasticity", "forcing")

#: The exchange terms of row j per element j-k: through its damper ``-c_e z'_k z'_j`` and its spring ``-k_e z_k z'_j``.
EXCHANGES = ("damper", "spring")


#: Nominal one-third-octave centre frequencies 10-500 Hz [Hz] (ISO 266), the ISO 10068 range.
THIRD_OCTAVES = (10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0, 100.0, 125.0, 160.0, 200.0, 250.0,
                 315.0, 400.0, 500.0)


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


def element_ends(model) -> np.ndarray:
    """0-based point indices of the two ends of every element, -1 for the ground: (e, 2) int.

    Examples
    --------
    >>> from harmonic import load
    >>> element_ends(load("iso10068-z")).tolist()
    [[-1, 0], [0, 1], [1, 2]]
    """
    index = {pid: i for i, pid in enumerate(model.point_ids)}
    return np.array([[index.get(end, -1) for end in e.between] for e in model.elements], dtype=int).reshape(-1, 2)


def element_segments(model) -> tuple[str, ...]:
    """Body segment of every element, in element order (``""`` where none applies).

    The rule: an element's own ``segment`` (model file) wins; otherwise the element
    belongs to the segment of its *distal* end, the end farther from the ground
    (more elements on the shortest path through the model's elements), a tie going
    to the end nearer the drive point, then to the second end listed. The element
    to the ground belongs to its one point. The damper of an element stands for the
    tissue between two lumped masses; the distal mass is the body part it holds
    (for the catalog: the shoulder joint ground-z1 to the shoulder-arm, the link
    z1-z2 to the elbow-forearm-wrist, the links into the hand and the fingers to the
    hand-tool), so the catalog models get the paper's three segments
    (shoulder-arm, elbow-forearm-wrist, hand-tool, eq. 4.9). If the chosen point has
    no ``segment``, the element has none (``""``) and its absorbed power is left out
    of the segment sums.

    Parameters
    ----------
    model : harmonic.Model

    Returns
    -------
    tuple of str, length e

    Examples
    --------
    >>> from harmonic import load
    >>> element_segments(load("iso10068-z"))
    ('shoulder-arm', 'elbow-forearm-wrist', 'hand-tool')
    >>> element_segments(load("dong2007-v1"))
    ('shoulder-arm', 'elbow-forearm-wrist', 'hand-tool', 'hand-tool', 'hand-tool')
    """
    ends = element_ends(model)
    n = model.n

    def distances(start: list[int]) -> np.ndarray:       # breadth-first over the elements; -1 is the ground
        dist = np.full(n + 1, np.inf)                     # index n stands for the ground
        dist[start] = 0.0
        frontier = list(start)
        while frontier:
            nxt = []
            for a, b in ends:
                a, b = (n if a < 0 else a), (n if b < 0 else b)
                for u, v in ((a, b), (b, a)):
                    if u in frontier and dist[v] > dist[u] + 1:
                        dist[v] = dist[u] + 1
                        nxt.append(v)
            frontier = nxt
        return dist

    from_ground, from_drive = distances([n]), distances([model.drive_index])
    out = []
    for e, (a, b) in zip(model.elements, ends):
        if e.segment is not None:
            out.append(e.segment)
            continue
        if a < 0 or b < 0:
            end = b if a < 0 else a
        else:
            key = lambda j: (from_ground[j], -from_drive[j])  # noqa: E731 (farther from ground, nearer the drive)
            end = a if key(a) > key(b) else b
        out.append(model.points[end].segment or "")
    return tuple(out)


def row_terms(Z, omega, m, C, K, ends, c, k, force):
    """Every term of every row of the energy equation: time mean, 2w amplitude and RMS.

    Row j (eq. 3.3, 3.4; see the module docstring): the diagonal terms
    ``m_j z''_j z'_j``, ``C_jj z'_j^2``, ``K_jj z_j z'_j``, the right-hand side
    ``F_j z'_j`` and, for every element e joining j to a point k, the exchange
    terms ``-c_e z'_k z'_j`` (damper) and ``-k_e z_k z'_j`` (spring). With
    ``V = i w Z`` and ``A = -w^2 Z`` a product of ``Im(X e^{iwt})`` and
    ``Im(Y e^{iwt})`` has the mean ``Re(X conj(Y)) / 2`` and the 2w amplitude
    ``-X Y / 2``; the means of inertia and elasticity are exactly 0 (``A conj(V)``
    and ``Z conj(V)`` are imaginary) and are set so.

    Parameters
    ----------
    Z : array_like, shape (..., F, n), complex
        Displacement amplitudes [m].
    omega : array_like, shape (F,)
        Angular frequencies [rad/s].
    m : array_like, shape (n,)
        Diagonal of M [kg] (tool mass included).
    C, K : array_like, shape (n, n)
        Damping and stiffness matrices (their diagonals are used).
    ends : ndarray, shape (e, 2), int
        :func:`element_ends` (-1: the ground).
    c, k : array_like, shape (e,)
        Element damping [N s/m] and stiffness [N/m].
    force : array_like, shape (..., F, n)
        Force amplitude on every point [N] (``F0`` on the drive point, 0 elsewhere).

    Returns
    -------
    row_mean, row_ac : ndarray, shape (..., F, n, 4)
        Mean [W] and complex 2w amplitude [W] of the terms :data:`ROW_TERMS`.
    exchange_mean, exchange_ac : ndarray, shape (..., F, n, e, 2)
        The same for the exchange terms :data:`EXCHANGES`; NaN where element e
        does not join point j to another point.

    Examples
    --------
    Two masses, ground-z1 and z1-z2: row 1 and row 2 balance in mean and at 2w.

    >>> from harmonic import Element, Model, Point
    >>> from harmonic.sweep import model_arrays
    >>> two = Model(name="two", drive="z2", tool_mass=0.0,
    ...             points=(Point("z1", "a", 1.0), Point("z2", "b", 0.5)),
    ...             elements=(Element(("ground", "z1"), 1e4, 10.0), Element(("z1", "z2"), 4e3, 5.0)))
    >>> m, C, K = model_arrays(two)
    >>> w = np.array([60.0])
    >>> Z = 2.0 * unit_response(m, C, K, w, 1)
    >>> fvec = np.array([[0.0, 2.0]])
    >>> rm, ra, em, ea = row_terms(Z, w, m, C, K, element_ends(two), two.dampings, two.stiffnesses, fvec)
    >>> res = rm[..., :3].sum(-1) + np.nansum(em, axis=(-2, -1)) - rm[..., 3]
    >>> bool(np.allclose(res, 0.0, atol=1e-15))
    True
    >>> res = ra[..., :3].sum(-1) + np.nansum(ea, axis=(-2, -1)) - ra[..., 3]
    >>> bool(np.allclose(res, 0.0, atol=1e-15))
    True
    """
    Z = np.asarray(Z, dtype=complex)
    w = np.asarray(omega, dtype=float)[..., None]
    V, A = 1j * w * Z, -np.square(w) * Z
    m = np.asarray(m, dtype=float)
    Cd, Kd = np.diagonal(np.asarray(C, dtype=float)), np.diagonal(np.asarray(K, dtype=float))
    F = np.asarray(force, dtype=float)
    zero = np.zeros(Z.shape)
    row_mean = np.stack([zero, 0.5 * Cd * (np.square(V.real) + np.square(V.imag)), zero,
                         0.5 * np.real(F * np.conj(V))], axis=-1)
    row_ac = np.stack([-0.5 * m * A * V, -0.5 * Cd * V * V, -0.5 * Kd * Z * V, -0.5 * F * V], axis=-1)
    ends = np.asarray(ends, dtype=int).reshape(-1, 2)
    ne = ends.shape[0]
    exchange_mean = np.full((*Z.shape, ne, 2), np.nan)
    exchange_ac = np.full((*Z.shape, ne, 2), complex(np.nan, np.nan))
    c, k = np.asarray(c, dtype=float), np.asarray(k, dtype=float)
    for e, (a, b) in enumerate(ends):            # a loop over the few elements, not over frequencies
        if a < 0 or b < 0:
            continue
        for j, other in ((a, b), (b, a)):
            for s, (coef, X) in enumerate(((c[e], V[..., other]), (k[e], Z[..., other]))):
                exchange_mean[..., j, e, s] = -0.5 * coef * np.real(X * np.conj(V[..., j]))
                exchange_ac[..., j, e, s] = 0.5 * coef * X * V[..., j]
    return row_mean, row_ac, exchange_mean, exchange_ac


def term_rms(mean, ac):
    """RMS over whole periods of a term with time mean ``mean`` and 2w amplitude ``ac``: ``sqrt(mean^2 + |ac|^2 / 2)``.

    Examples
    --------
    ``sin(t)^2 = 1/2 - cos(2t)/2``: mean 1/2, amplitude -1/2, mean square 3/8.

    >>> float(term_rms(0.5, -0.5) ** 2)
    0.375
    """
    ac = np.asarray(ac)
    return np.sqrt(np.square(mean) + 0.5 * (np.square(ac.real) + np.square(ac.imag)))


def segment_sums(x, segments, names):
    """Sums of the last axis of ``x`` (..., e) over the elements of each segment: (..., len(names)).

    ``segments`` (length e) names the segment of every element (:func:`element_segments`);
    a segment without an element is NaN.

    Examples
    --------
    >>> segment_sums(np.array([1.0, 2.0, 4.0]), ("a", "b", "b"), ("a", "b", "c")).tolist()
    [1.0, 6.0, nan]
    """
    x = np.asarray(x, dtype=float)
    out = np.full((*x.shape[:-1], len(names)), np.nan)
    for s, name in enumerate(names):
        mine = [e for e, seg in enumerate(segments) if seg == name]
        if mine:
            out[..., s] = x[..., mine].sum(axis=-1)
    return out


def sine_quantities(H, omega, amplitude, c, incidence, drive: int, *, segments=None, names=(), frequency=None,
                    want=None):
    """The biodynamic quantities of a sine on the drive point, from the unit-force response ``H``.

    Parameters
    ----------
    H : array_like, shape (..., F, n), complex
        Unit-force displacement amplitudes [m/N] (:func:`unit_response`), any leading batch axes
        (parameter sets).
    omega : array_like, shape (F,)
        Angular frequencies [rad/s].
    amplitude : array_like, broadcasting against (..., F)
        Force amplitude F0 [N] (peak) on the drive point (per frequency for a prescribed
        acceleration, :func:`force_for_acceleration`).
    c : array_like, shape (..., e) or (e,)
        Element dampings [N s/m].
    incidence : ndarray, shape (e, n)
        Signed incidence matrix.
    drive : int
        0-based drive point.
    segments, names : keyword-only
        The element segments (:func:`element_segments`) and the segment labels of
        ``absorbed_segment`` (:func:`segment_sums`); None: no segment sums.
    frequency : array_like, shape (F,), keyword-only
        f [Hz] for the Wh weighting (default ``omega / 2 pi``).
    want : collection of str, keyword-only
        Compute only these of the outputs (default: all).

    Returns
    -------
    dict of str to ndarray
        ``displacement`` (..., F, n) [m]; ``impedance`` [N s/m], ``apparent_mass`` [kg]
        (complex, (..., F)); ``transmissibility`` (..., F, n) [1] complex;
        ``force_amplitude``, ``input_power`` [W], ``a_rms``, ``a_hw`` [m/s^2] (..., F);
        ``absorbed`` (..., F, e) [W] and ``absorbed_segment`` (..., F, segments) [W].
        The RMS drive-point accelerations of a sine are ``a_rms = w^2 |Z_d| / sqrt 2``
        and ``a_hw = |Wh(f)| a_rms`` (ISO 5349-1).

    Examples
    --------
    A mass m alone: ``H = -1 / (w^2 m)``, so ``a_rms = F0 / (m sqrt 2)`` and no power flows in.

    >>> w = np.array([10.0])
    >>> q = sine_quantities(np.array([[-1.0 / (w[0] ** 2 * 2.0) + 0j]]), w, 4.0, np.zeros(0), np.zeros((0, 1)), 0)
    >>> round(float(q["a_rms"][0]), 12), float(q["input_power"][0])
    (1.414213562373, 0.0)
    """
    from .weighting import wh

    H = np.asarray(H, dtype=complex)
    omega = np.asarray(omega, dtype=float)
    Hd = H[..., drive]
    F0 = np.broadcast_to(np.asarray(amplitude, dtype=float), Hd.shape)
    every = ("displacement", "impedance", "apparent_mass", "transmissibility", "force_amplitude", "input_power",
             "absorbed", "a_rms", "a_hw", *(("absorbed_segment",) if segments is not None else ()))
    want = set(every if want is None else want)
    out = {}
    Z = F0[..., None] * H if want & {"displacement", "absorbed", "absorbed_segment"} else None
    if "displacement" in want:
        out["displacement"] = Z
    if "impedance" in want:
        out["impedance"] = impedance(Hd, omega)
    if "apparent_mass" in want:
        out["apparent_mass"] = apparent_mass(Hd, omega)
    if "transmissibility" in want:
        out["transmissibility"] = transmissibility(H, drive)
    if "force_amplitude" in want:
        out["force_amplitude"] = np.array(F0)
    if "input_power" in want:
        out["input_power"] = input_power(Hd, omega, F0)
    if want & {"a_rms", "a_hw"}:
        a_rms = np.square(omega) * F0 * np.abs(Hd) / np.sqrt(2.0)
        out["a_rms"] = a_rms
        if "a_hw" in want:
            f = omega / (2.0 * np.pi) if frequency is None else np.asarray(frequency, dtype=float)
            out["a_hw"] = np.abs(wh(f)) * a_rms
    if want & {"absorbed", "absorbed_segment"}:
        absorbed = absorbed_power(Z, omega, c, incidence)
        out["absorbed"] = absorbed
        if segments is not None:
            out["absorbed_segment"] = segment_sums(absorbed, segments, names)
    return {k: v for k, v in out.items() if k in want}
