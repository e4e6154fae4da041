"""Steady response to any excitation (sine, periodic, pulse train, random bands): powers, absorbed, a_hw.

:func:`respond` returns the paper's RMS powers (inertia, loss, elasticity per
point, their total and shares, eq. 4.2-4.9) under an excitation of
:mod:`harmonic.excitation`, with the time-mean input power, the power absorbed
by each element's damper and by each body segment, and the unweighted and
ISO 5349-1 Wh-weighted RMS acceleration of the drive point (:doc:`/guide/biodynamics`,
:doc:`/guide/weighting`).
All in closed form; no time stepping.

Periodic excitations (``Sine``, ``Periodic``), force
``F(t) = F_mean + sum_k Im(F_k e^{i k w0 t})``: the response is the sum of the
harmonic responses, ``Z_k = F_k H(k w0)`` with ``H`` the unit-force displacement
response (eq. 3.1, 3.2). Then

- the paper's powers: RMS over one period, exact from N > 4H samples
  (:func:`harmonic.engine.products.periodic_powers`); for a :class:`Sine`, the
  closed form ``RMS(xy)^2 = mean(xy)^2 + |X|^2 |Y|^2 / 8`` of two same-frequency harmonics
  (:doc:`/guide/steady`, :func:`harmonic.engine.products.steady_powers`);
- input power ``sum_k Re(F_k conj(i w_k Z_dk)) / 2`` and absorbed power of element e
  ``sum_k c_e w_k^2 |Z_ak - Z_bk|^2 / 2`` (products of different harmonics average
  to zero); their balance is exact;
- ``a_rms^2 = sum_k |A_dk|^2 / 2`` and ``a_hw^2 = sum_k |Wh(k f0)|^2 |A_dk|^2 / 2``
  with ``A_dk = -w_k^2 Z_dk``.

The harmonics given are the whole force: nothing is truncated.

Pulse trains of a force (:class:`PulseTrain`) are exact, not harmonic sums: the
pulse is analytic on each piece of a period (the pulse, the gap; the triangle's two
halves), so the periodic state is the modal exponentials of each piece chained
with the periodicity condition ``x(P) = x(0)``, and every mean and RMS over the
period (the paper's powers, input and absorbed power, ``a_rms``, and ``a_hw`` with
the Wh filter's states in the state vector) is integrated to rounding
(:mod:`harmonic.engine.periodic`), batched over models (up to 8 points in one batch,
the smaller padded with unforced, decoupled points that stay at rest). The
``harmonics`` of a PulseTrain only sizes the spectrum outputs (``line_input_power``,
``excitation_amplitude``). At a resonance so sharp that the periodic state is not
determined in double precision (an undamped mode on a harmonic), a one-line error
names the mode and its damping; the same for a :class:`Sine` or :class:`Periodic`
within ``1e-6`` of an undamped mode.

``force_rms`` is the RMS of the dynamic force ``F(t) - F_mean`` in every measure (steady
or window, with or without ``static``): the static feed force is reported apart.

The mean ``F_mean`` is the
static feed force: by default it is excluded from the vibration (it moves
nothing periodic) and reported in the coordinate ``static_force``; with
``static=True`` the static deflection ``z0 = K^{-1} e_d F_mean`` is added to the
displacement, which changes the elasticity term ``K_jj z_j z'_j`` only.

Prescribed acceleration (``quantity="acceleration"``): for a :class:`Sine`, the
force amplitude ``A / |w^2 H_dd|`` (:doc:`/guide/excitations`); for a periodic waveform,
each harmonic's complex force ``F_k = -A_k / (w_k^2 H_dd(w_k))``, so that the
drive-point acceleration harmonic is exactly ``A_k`` (for one harmonic the two
differ by a phase only, and every power is the same). A pulse train of an
acceleration is summed over harmonics, as many as leave out at most 1e-10 of its
mean square (:meth:`PulseTrain.harmonic_sum`; a one-line warning where 16384 do not,
as for rectangular pulses, whose harmonics fall as 1/k).

Random excitation (:class:`RandomBands`), stationary zero-mean Gaussian with the
one-sided force PSD ``S`` (for an acceleration, ``S / |w^2 H_dd|^2``):
``E[x y] = int S Re(H_x conj(H_y)) df`` per band. For a force, in partial fractions
over the modes (:func:`harmonic.engine.spectral.modal_band_moments`: exact for any
damping, the pole of a nearly undamped mode included, with the poles from their
Hermitian forms so that light damping keeps its relative accuracy), else, and where
that estimates worse, adaptively to an error estimate of 1e-11
(:func:`harmonic.engine.spectral.band_integrals`, cut at the modes and, for an
acceleration, at the zeros of ``H_dd``). An ``integration_error`` above 1e-11 is an
error naming the lightest-damped mode; a band over an undamped mode is refused (its
variance is infinite). Then the Gaussian moment identities of
:func:`harmonic.engine.products.gaussian_powers`. The
means (input, absorbed) equal those of a sine of the same variance; the RMS of a
power product is sqrt(2) times the sine's.

The finite window from rest (``window=T``, periodic forces): the response from
rest, chained period by period from ``x(0) = 0`` in the same closed forms (the
secular terms ``t e^{i w t}`` of an undamped resonance included, nothing split into
a large periodic part and a large transient), the Wh filter started at rest too;
every integrand over [0, T] is integrated to rounding
(:func:`harmonic.engine.periodic.window_integrals`); with ``static=True`` the mean
force is applied from t = 0. Not offered for a random excitation (a response
started from rest is not stationary: the steady statistics are the ones offered)
nor for a prescribed acceleration (from rest, the steady-state force does not give
the prescribed motion).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr

from ._version import __version__
from .assemble import diagonals
from .errors import HarmonicError
from .finite import check_result
from .excitation import UNITS, PulseTrain, RandomBands, Sine, expand
from .model import SEGMENTS, Model
from .quantities import absorbed_power, element_segments, unit_response
from .engine.spectral import RTOL, band_integrals
from .engine.products import KINDS, gaussian_powers, periodic_powers, product_mean, steady_powers, total_and_share
from .sweep import _check_scalar, model_arrays, resolve_variants
from .weighting import wh

__all__ = ["respond", "check_window", "static_deflection"]

_EXCITATIONS = (Sine, PulseTrain, RandomBands)


def _is_excitation(x) -> bool:
    from .excitation import Periodic

    return isinstance(x, (Sine, Periodic, PulseTrain, RandomBands))


def static_deflection(K, drive: int, mean: float) -> np.ndarray:
    """``z0 = K^{-1} e_d F_mean`` (n,) [m]: the deflection under the static feed force.

    Examples
    --------
    >>> static_deflection(np.array([[200.0]]), 0, 50.0).tolist()
    [0.25]
    """
    e = np.zeros(K.shape[-1])
    e[drive] = mean
    return np.linalg.solve(K, e)


def _eigenvalues(m, C, K) -> np.ndarray:
    """Eigenvalues (2n,) of the first-order system ``[[0, I], [-M^-1 K, -M^-1 C]]``."""
    n = m.size
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -K / m[:, None]
    A[n:, n:] = -C / m[:, None]
    return np.linalg.eigvals(A)


def _modes(m, C, K, drive: int, *, clamped: bool) -> np.ndarray:
    """Breakpoints [Hz]: damped natural frequencies and half-power points (and of the clamped system)."""
    out = []
    systems = [(m, C, K)]
    if clamped and m.size > 1:
        keep = [i for i in range(m.size) if i != drive]
        systems.append((m[keep], C[np.ix_(keep, keep)], K[np.ix_(keep, keep)]))
    for mm, CC, KK in systems:
        lam = _eigenvalues(mm, CC, KK)
        fr, bw = np.abs(lam.imag) / (2 * np.pi), np.abs(lam.real) / (2 * np.pi)
        for s in (0.0, 1.0, -1.0, 3.0, -3.0):
            out.append(fr + s * bw)
    bp = np.concatenate(out)
    return bp[bp > 0]


def _periodic(model: Model, exc, static: bool) -> dict:
    m, C, K = model_arrays(model)
    Cd, Kd = diagonals(C, K)
    d = model.drive_index
    shown = _lines(exc)[0].size                                 # lines of the spectrum outputs
    if isinstance(exc, PulseTrain):                             # a prescribed acceleration: H automatic
        exc = exc.harmonic_sum()
    k, F = exc.coefficients()
    f0 = float(exc.fundamental)
    w0 = 2.0 * np.pi * f0
    wk = w0 * k
    _check_resonance(model, wk, k, exc.quantity)
    H = unit_response(m, C, K, wk, d)                           # (H, n)
    Hd = H[:, d]
    if exc.quantity == "acceleration":
        if isinstance(exc, Sine):
            F = np.abs(F) / np.abs(wk**2 * Hd)                  # F0 = A / |w^2 H_dd|: |A_d| = A
        else:
            F = -F / (wk**2 * Hd)                               # A_dk = -w_k^2 H_dd F_k = prescribed A_k
        F = F.astype(complex)
    Z = F[:, None] * H                                          # (H, n)
    if isinstance(exc, Sine):
        p = steady_powers(Z[0], wk[0], m, Cd, Kd)
    else:
        z0 = static_deflection(K, d, exc.mean) if (static and exc.mean != 0) else None
        p = periodic_powers(Z, (w0, k), m, Cd, Kd, static=z0)
    line_input = product_mean(F, 1j * wk * Z[:, d])             # (H,) Re(F conj(V_d)) / 2
    absorbed = absorbed_power(Z, wk, model.dampings, model.incidence()).sum(axis=0)   # (e,)
    A2 = np.abs(wk**2 * Z[:, d]) ** 2 / 2.0
    return {**p, "input_power": float(line_input.sum()), "absorbed": absorbed,
            "a_rms": math.sqrt(float(A2.sum())),
            "a_hw": math.sqrt(float(np.sum(np.abs(wh(k * f0)) ** 2 * A2))),
            "force_rms": math.sqrt(float(np.sum(np.abs(F) ** 2) / 2.0)),
            "line_input": line_input[:shown], "error": float("nan")}


def _random(model: Model, exc: RandomBands) -> dict:
    m, C, K = model_arrays(model)
    Cd, Kd = diagonals(C, K)
    d, n = model.drive_index, model.n
    B, c = model.incidence(), model.dampings
    acc = exc.quantity == "acceleration"

    def integrand(f):
        w = 2.0 * np.pi * f
        H = unit_response(m, C, K, w, d)                        # (M, n)
        h2 = H.real**2 + H.imag**2
        w2 = (w * w)[:, None]
        dH = H @ B.T
        cols = [h2, w2 * h2, w2 * w2 * h2, (-w * H[:, d].imag)[:, None],
                c * w2 * (dH.real**2 + dH.imag**2),
                (np.abs(wh(f)) ** 2 * w**4 * h2[:, d])[:, None], np.ones((f.size, 1))]
        out = np.concatenate(cols, axis=1)
        if acc:
            out /= (w**4 * h2[:, d])[:, None]                   # force PSD S / |w^2 H_dd|^2
        return out

    t = exc.table
    _check_band_modes(model, t, acc)
    exact = None if acc else _band_closed_form(model, t[:, :2])
    S = t[:, 2:3]
    if exact is not None:
        I, err = exact
    if exact is None or np.any((err * S).sum(axis=0) > RTOL * np.abs((I * S).sum(axis=0))):
        Iq, eq = band_integrals(integrand, t[:, :2], breakpoints=_modes(m, C, K, d, clamped=acc))
        if exact is None:
            I, err = Iq, eq
        else:                                  # per moment, the method with the smaller error estimate
            better = (eq * S).sum(axis=0) < (err * S).sum(axis=0)
            I, err = np.where(better, Iq, I), np.where(better, eq, err)
    mom = (I * S).sum(axis=0)
    e_abs = (err * S).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.where(mom > 0, e_abs / mom, 0.0)
    if float(rel.max()) > RTOL:
        worst = _lightest_mode(model, acc)
        raise HarmonicError(f"{model.id or model.name!r}: the spectral integrals of {exc.label!r} reach only "
                            f"{float(rel.max()):.1e} relative (documented {RTOL:g}); the lightest-damped mode"
                            f"{' (drive point held)' if acc else ''} is at {worst[0]:.6g} Hz, damping ratio "
                            f"{worst[1]:.3g}")
    Ezz, Evv, Eaa = mom[:n], mom[n:2 * n], mom[2 * n:3 * n]
    p = gaussian_powers(Ezz, Evv, Eaa, m, Cd, Kd)
    ne = c.size
    return {**p, "input_power": float(mom[3 * n]), "absorbed": mom[3 * n + 1:3 * n + 1 + ne],
            "a_rms": math.sqrt(float(Eaa[d])), "a_hw": math.sqrt(float(mom[3 * n + 1 + ne])),
            "force_rms": math.sqrt(float(mom[-1])), "line_input": I[:, 3 * n] * t[:, 2],
            "error": float(rel.max())}


def _system_modes(model: Model, clamped: bool) -> np.ndarray:
    """Eigenvalues of the model (``clamped``: with the drive point held, the zeros of ``H_dd``)."""
    m, C, K = model_arrays(model)
    keep = np.arange(model.n)
    if clamped:
        keep = keep[keep != model.drive_index]
        if keep.size == 0:
            return np.zeros(0, dtype=complex)
    return _eigenvalues(m[keep], C[np.ix_(keep, keep)], K[np.ix_(keep, keep)])


def _lightest_mode(model: Model, clamped: bool) -> tuple[float, float]:
    """(undamped natural frequency [Hz], damping ratio) of the lightest-damped oscillating mode."""
    lam = _system_modes(model, clamped)
    lam = lam[lam.imag > 0] if np.any(lam.imag > 0) else lam
    if lam.size == 0:
        return float("nan"), float("nan")
    zeta = -lam.real / np.abs(lam)
    i = int(np.argmin(zeta))
    return float(abs(lam[i]) / (2 * np.pi)), float(zeta[i])


#: Damping ratio below which a mode inside a band of a prescribed acceleration (integrated adaptively, the
#: drive point held) is refused at once: the peak is narrower than the adaptive rule resolves.
ZETA_ADAPTIVE = 1e-7


def _check_band_modes(model: Model, table, clamped: bool) -> None:
    """Refuse a band with PSD > 0 across an undamped mode (the variance of the response is infinite), or, for a
    prescribed acceleration, across a mode with the drive point held damped below :data:`ZETA_ADAPTIVE`."""
    lam = _system_modes(model, clamped)
    if clamped:
        for lj in lam[lam.imag > 0]:
            zeta, f = -lj.real / abs(lj), lj.imag / (2 * np.pi)
            hit = (table[:, 0] <= f) & (f <= table[:, 1]) & (table[:, 2] > 0)
            if 1e-14 < zeta < ZETA_ADAPTIVE and hit.any():
                lo, hi = table[np.flatnonzero(hit)[0], :2]
                raise HarmonicError(f"{model.id or model.name!r}: the random band {lo:g}-{hi:g} Hz of a prescribed "
                                    f"acceleration covers the mode (drive point held) at {f:.6g} Hz, damping ratio "
                                    f"{zeta:.3g}, below {ZETA_ADAPTIVE:g}: its peak is too narrow to integrate; "
                                    "add damping, or prescribe a force")
    for lj in lam[lam.imag > 0]:
        if -lj.real <= 1e-14 * abs(lj):
            f = lj.imag / (2 * np.pi)
            hit = (table[:, 0] <= f) & (f <= table[:, 1]) & (table[:, 2] > 0)
            if hit.any():
                lo, hi = table[np.flatnonzero(hit)[0], :2]
                raise HarmonicError(f"{model.id or model.name!r}: the random band {lo:g}-{hi:g} Hz covers the "
                                    f"undamped mode{' (drive point held)' if clamped else ''} at {f:.6g} Hz "
                                    f"(damping ratio 0 to rounding): the variance of the response is "
                                    "infinite; add damping")


def _band_closed_form(model: Model, bands):
    """The moments of :func:`_random` per unit PSD in partial fractions (:func:`~harmonic.engine.spectral.modal_band_moments`).

    Outputs of the system with the Wh filter: ``z_j``, ``z'_j``, ``z''_j``, the force, each element's
    relative velocity and the weighted acceleration; None where the closed form declines (ill-conditioned
    eigenvectors, nearly coinciding modes): then adaptive quadrature.
    """
    from .engine.spectral import modal_band_moments

    A, b, (m, C, K, Cw) = _augmented(model)
    n, d, s = model.n, model.drive_index, A.shape[0]
    inc = model.incidence().astype(float)
    e = inc.shape[0]
    rows = np.zeros((3 * n + 1 + e + 1, s))
    D = np.zeros(rows.shape[0])
    rows[:n, :n] = np.eye(n)
    rows[n:2 * n, n:2 * n] = np.eye(n)
    rows[2 * n:3 * n] = A[n:2 * n]
    D[2 * n:3 * n] = b[n:2 * n]
    D[3 * n] = 1.0                                                  # the force
    rows[3 * n + 1:3 * n + 1 + e, n:2 * n] = inc
    rows[-1, 2 * n:] = Cw
    F = 3 * n
    pairs = [(i, i) for i in range(3 * n)] + [(F, n + d)] + [(F + 1 + j, F + 1 + j) for j in range(e)] + \
        [(rows.shape[0] - 1, rows.shape[0] - 1), (F, F)]
    got = modal_band_moments(A, b, rows, D, np.array(pairs), bands, second_order=(m, C, K))
    if got is None:
        return None
    I, bound = got
    I[:, 3 * n + 1:3 * n + 1 + e] *= model.dampings
    bound[:, 3 * n + 1:3 * n + 1 + e] *= model.dampings
    return I, bound


def _lines(exc):
    """(frequency (L,) [Hz], amplitude (L,)) of the excitation's spectrum: harmonics or band centres."""
    if isinstance(exc, RandomBands):
        t = exc.table
        return np.sqrt(t[:, 0] * t[:, 1]), np.sqrt(t[:, 2] * (t[:, 1] - t[:, 0]))
    k, F = exc.coefficients()
    return k * float(exc.fundamental), np.abs(F)


def _kind(exc) -> str:
    return {"Sine": "sine", "Periodic": "periodic", "PulseTrain": "pulse-train",
            "RandomBands": "random"}[type(exc).__name__]


def _excitations(excitation):
    """(list of scalar excitations, parameter name or None, parameter values or None)."""
    if _is_excitation(excitation):
        return expand(excitation)
    if isinstance(excitation, Sequence) and not isinstance(excitation, str) and len(excitation) > 0:
        items = list(excitation)
        for i, e in enumerate(items):
            if not _is_excitation(e):
                raise HarmonicError(f"excitation[{i}] must be a Sine, Periodic, PulseTrain or RandomBands, "
                                    f"got {type(e).__name__}")
            if len(expand(e)[0]) > 1:
                raise HarmonicError(f"excitation[{i}]: in a list of excitations each parameter must be a number "
                                    "(an array parameter makes the dimension of one excitation)")
        return items, None, None
    raise HarmonicError(f"excitation must be a Sine, Periodic, PulseTrain, RandomBands or a non-empty list of "
                        f"them, got {type(excitation).__name__}")


def check_window(window, excitations=()) -> float | None:
    """The window T [s] (None: steady state); a one-line HarmonicError where it is not offered.

    Offered for periodic forces (``quantity="force"``). Not for a random excitation:
    its response started from rest is not stationary (the steady statistics are
    the ones offered); not for a prescribed acceleration: the motion from rest
    under the steady-state force is not the prescribed one.
    """
    if window is None:
        return None
    T = _check_scalar(window, "window", allow_zero=False)
    for e in excitations:
        if isinstance(e, RandomBands):
            raise HarmonicError(f"window={T:g}: not offered for a random excitation (a response started from rest "
                                "is not stationary; respond gives the stationary statistics)")
        if e.quantity != "force":
            raise HarmonicError(f"window={T:g}: not offered for a prescribed acceleration (from rest the motion "
                                "is not the prescribed one); use quantity='force'")
    return T


@functools.lru_cache(maxsize=1)
def _wh_cached():
    from .weighting import wh_state_space

    return tuple(x.tobytes() for x in wh_state_space()), tuple(x.shape for x in wh_state_space())


def _wh():
    """The Wh state space (A_w, B_w, C_w), fresh arrays from a cached copy."""
    data, shapes = _wh_cached()
    return tuple(np.frombuffer(b, dtype=float).reshape(sh).copy() for b, sh in zip(data, shapes))


def _augmented(model: Model):
    """``(A, b, parts)``: first-order system x = [z, v, x_w] with the Wh filter on the drive acceleration."""
    m, C, K = model_arrays(model)
    n, d = model.n, model.drive_index
    Aw, Bw, Cw = _wh()
    q = Aw.shape[0]
    A = np.zeros((2 * n + q, 2 * n + q))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -K / m[:, None]
    A[n:2 * n, n:2 * n] = -C / m[:, None]
    A[2 * n:, 2 * n:] = Aw
    A[2 * n:, :2 * n] += Bw @ A[n + d:n + d + 1, :2 * n]                 # filter input: z''_d
    b = np.zeros(2 * n + q)
    b[n + d] = 1.0 / m[d]
    b[2 * n:] = Bw[:, 0] / m[d]
    return A, b, (m, C, K, Cw[0])


@functools.lru_cache(maxsize=32)
def _system(model: Model) -> tuple:
    """``(A, b, m, C_jj, K_jj, incidence, dampings, C_w)`` of :func:`_augmented` and the integrand, read-only,
    made once per model (a Model is immutable)."""
    A, b, (m, C, K, Cw) = _augmented(model)
    out = (A, b, np.array(m), *(np.array(x) for x in diagonals(C, K)), model.incidence().astype(float),
           np.asarray(model.dampings, dtype=float), Cw)
    for x in out:
        x.flags.writeable = False
    return out


#: In the steady state under a pulse train, models of up to this many points share one batch, the smaller
#: ones padded with unforced, decoupled points (:func:`_padded`).
PAD_POINTS = 8


@functools.lru_cache(maxsize=32)
def _padded(model: Model, n: int, e: int) -> tuple:
    """:func:`_system` of a model padded to ``n`` points and ``e`` elements, read-only.

    The extra points ``j = 0, 1, ..`` obey ``z'' = -a b z - (a + b) z'`` with ``a = 2 j + 1``, ``b = 2 j + 2``
    (eigenvalues ``-a``, ``-b``: slow, real, distinct) and are neither forced nor coupled: their states stay 0
    and the model's response is unchanged; the extra elements have no damper and no ends.
    """
    own = _system(model)
    ni, ei = model.n, len(model.elements)
    if (ni, ei) == (n, e):
        return own
    A0, b0, m0, Cd0, Kd0, inc0, c0, Cw = own
    q = Cw.size
    idx = np.concatenate([np.arange(ni), n + np.arange(ni), 2 * n + np.arange(q)])   # the model's states
    A = np.zeros((2 * n + q, 2 * n + q))
    A[np.ix_(idx, idx)] = A0
    for j, k in enumerate(range(ni, n)):
        a_, b_ = 2.0 * j + 1.0, 2.0 * j + 2.0
        A[k, n + k], A[n + k, k], A[n + k, n + k] = 1.0, -a_ * b_, -(a_ + b_)
    b = np.zeros(2 * n + q)
    b[idx] = b0
    m, Cd, Kd = np.ones(n), np.zeros(n), np.zeros(n)
    m[:ni], Cd[:ni], Kd[:ni] = m0, Cd0, Kd0
    inc, c = np.zeros((e, n)), np.zeros(e)
    inc[:ei, :ni], c[:ei] = inc0, c0
    out = (A, b, m, Cd, Kd, inc, c, Cw)
    for x in out:
        x.flags.writeable = False
    return out


def _forcing(exc, static: bool):
    """The force as :class:`harmonic.engine.periodic.Forcing` (its dynamic part unless ``static``)."""
    from .engine.periodic import Forcing

    if isinstance(exc, PulseTrain):
        return exc.forcing(dynamic=not static)
    k, F = exc.coefficients()
    return Forcing.harmonic(2.0 * np.pi * float(exc.fundamental), k, F, float(exc.mean) if static else 0.0)


def _batch_integrand(models, static_mean):
    """``(A, b, integrand)`` of a batch of models, padded to the most points and elements (:func:`_padded`).

    The integrand columns (the window measure's algebra): the squares of the paper's three
    powers (n each), the input power ``F z'_d``, each element's dissipation ``c_e (z'_a - z'_b)^2``,
    ``z''_d^2``, ``a_w^2`` (Wh filter output) and ``(F - F_mean)^2`` (the dynamic force).
    """
    n, e = max(mm.n for mm in models), max(len(mm.elements) for mm in models)
    A, b, m, Cd, Kd, inc, c, Cw = (np.stack(v) for v in zip(*[_padded(mm, n, e) for mm in models]))
    Cw = Cw[0]
    d = np.array([mm.drive_index for mm in models])
    rows = A[:, n:2 * n]                                                    # (B, n, s)
    bv = b[:, n:2 * n]
    Fm = np.asarray(static_mean, dtype=float)[:, None]                       # (B, 1)
    every = np.arange(len(models))

    def integrand(x, f, members=None):
        # members: the batch indices of x's rows, where the engine splits the batch (modal and dense members)
        k = every if members is None else np.asarray(members)
        sel = np.arange(k.size)
        z, v = x[..., :n], x[..., n:2 * n]
        acc = x @ np.swapaxes(rows[k], 1, 2) + f[..., None] * bv[k][:, None, :]
        vd = v[sel, :, d[k]]
        ad = acc[sel, :, d[k]]
        dv = v @ np.swapaxes(inc[k], 1, 2)
        aw = x[..., 2 * n:] @ Cw
        return np.concatenate([(m[k][:, None] * acc * v) ** 2, (Cd[k][:, None] * v * v) ** 2,
                               (Kd[k][:, None] * z * v) ** 2, (f * vd)[..., None], c[k][:, None] * dv * dv,
                               (ad * ad)[..., None], (aw * aw)[..., None], ((f - Fm[k]) ** 2)[..., None]], axis=-1)

    return A, b, integrand


def _degree(models) -> np.ndarray:
    """The integrand's degree in each state of :func:`_batch_integrand` (s,): 4 in the body's (squared power
    products), 2 in the Wh filter's (its output is only squared)."""
    n, q = max(mm.n for mm in models), _wh()[0].shape[0]
    return np.concatenate([np.full(2 * n, 4.0), np.full(q, 2.0)])


def _exact_results(models, exc, static: bool, window) -> list[dict]:
    """Exact periodic state (pulse trains) or window from rest (every periodic force) of a batch of models.

    Pieces of the force over a period (:meth:`PulseTrain.forcing`, or one piece of harmonics), modal closed
    forms and Gauss-Legendre to rounding (:mod:`harmonic.engine.periodic`); every mean divided by the span.
    """
    from .engine import periodic as engine

    forcing = _forcing(exc, static)
    mean = float(exc.mean) if (exc.quantity == "force" and static) else 0.0      # applied with the force
    A, b, integrand = _batch_integrand(models, [mean] * len(models))
    name = (lambda i: repr(models[i].id or models[i].name))                # noqa: E731
    if window is None:
        span = forcing.period
        I = engine.periodic_integrals(A, b, integrand, forcing, name=name, degree=_degree(models)) / span
    else:
        span = float(window)
        I = engine.window_integrals(A, b, integrand, forcing, span, name=name, degree=_degree(models)) / span
    n, e = max(mm.n for mm in models), max(len(mm.elements) for mm in models)      # the batch's (padded)
    lines = _line_inputs(models, exc) if window is None else None
    out = []
    for i, model in enumerate(models):
        row, ni, ei = I[i], model.n, len(model.elements)
        r = {"inertia": np.sqrt(row[:ni]), "loss": np.sqrt(row[n:n + ni]), "elasticity": np.sqrt(row[2 * n:2 * n + ni]),
             "input_power": float(row[3 * n]), "absorbed": row[3 * n + 1:3 * n + 1 + ei],
             "a_rms": math.sqrt(row[-3]), "a_hw": math.sqrt(row[-2]), "force_rms": math.sqrt(row[-1]),
             "error": float("nan")}
        if window is None:
            r["line_input"] = lines[i]
        else:
            r["line_input"] = np.full(_lines(exc)[0].size, np.nan)
        out.append(r)
    return out


def _line_inputs(models, exc) -> np.ndarray:
    """Time-mean input power of each harmonic kept in the spectrum (B, H) [W]: ``Re(F_k conj(i w_k Z_dk)) / 2``,
    one batched solve per size and drive index."""
    k, F = exc.coefficients()
    wk = 2.0 * np.pi * float(exc.fundamental) * k
    arrays = [model_arrays(mm) for mm in models]
    out = np.empty((len(models), k.size))
    groups: dict = {}
    for i, mm in enumerate(models):
        groups.setdefault((mm.n, mm.drive_index), []).append(i)
    for (_, d), idx in groups.items():
        m, C, K = (np.stack([arrays[i][j] for i in idx]) for j in range(3))
        Zd = F * unit_response(m, C, K, wk, d)[..., d]                     # (b, H)
        out[idx] = product_mean(F, 1j * wk * Zd)
    return out


def _exact_pairs(models, items, static: bool, window) -> dict:
    """``{(variant, excitation): result}`` of the pairs computed exactly, in batches of models.

    Pulse-train forces in the steady state, and every window from rest. With one BLAS thread throughout
    (:func:`harmonic.engine.periodic.one_blas_thread`): the products and solves are of small stacked matrices.
    """
    from .engine.periodic import one_blas_thread

    exact = [j for j, exc in enumerate(items) if not isinstance(exc, RandomBands)
             and (window is not None or (isinstance(exc, PulseTrain) and exc.quantity == "force"))]
    if not exact:
        return {}
    groups: dict = {}
    for i, mm in enumerate(models):                      # a window keeps equal shapes (its transient's scale is
        small = window is None and mm.n <= PAD_POINTS    # per state: an unforced padded state would never decay)
        groups.setdefault("padded" if small else (mm.n, len(mm.elements)), []).append(i)
    out = {}
    with one_blas_thread():
        for j in exact:
            for idx in groups.values():
                with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                    res = _exact_results([models[i] for i in idx], items[j], static, window)
                for i, r in zip(idx, res):
                    out[(i, j)] = r
    return out


def _check_resonance(model: Model, wk, k, quantity: str) -> None:
    """Refuse a steady state at a resonance: a mode with ``|i w_k - lambda| < RESONANCE |lambda|``.

    For a force, the modes of the model; for a prescribed acceleration, those with the drive point held
    (the zeros of ``H_dd``). There the steady amplitude is not determined to 1e-10 by double-precision
    inputs (undamped: it does not exist).
    """
    from .engine.periodic import RESONANCE, Resonance

    m, C, K = model_arrays(model)
    keep = np.arange(model.n)
    if quantity == "acceleration":
        keep = keep[keep != model.drive_index]
        if keep.size == 0:
            return
    lam = _eigenvalues(m[keep], C[np.ix_(keep, keep)], K[np.ix_(keep, keep)])
    wk = np.atleast_1d(np.asarray(wk, dtype=float))
    gap = np.abs(1j * wk[:, None] - lam[None, :])
    bad = np.argwhere(gap < RESONANCE * np.abs(lam)[None, :])
    if bad.size:
        h, j = bad[0]
        msg = Resonance(0, complex(lam[j]), int(np.atleast_1d(k)[h])).message(repr(model.id or model.name))
        if quantity == "acceleration":
            msg = msg.replace("the mode at", "the mode (drive point held) at")
        raise HarmonicError(msg)


def respond(variants, excitation, *, tool_mass: float | None = None, window: float | None = None,
            static: bool = False, as_: str | None = None, fmax: float | None = None) -> xr.Dataset:
    """Steady response of the variants to an excitation: the paper's powers, input, absorbed, a_rms, a_hw.

    Parameters
    ----------
    variants : "all", str, path, Model or list of them
        As in :func:`harmonic.sweep`.
    excitation : Sine, Periodic, PulseTrain, RandomBands, or a list of them
        A list, or one excitation with a 1-D array for one of its ``PARAMETERS``
        (blow rate, pulse width, band scale, ...), makes the ``excitation`` dimension
        (the array values become a coordinate of that name).
    tool_mass : float or None, keyword-only
        Tool mass on the drive point [kg] of every variant. None (the default): a
        Model keeps its own tool mass; catalog names and model files get the paper's 6 kg.
    window : float or None, keyword-only
        None: steady state. T [s]: RMS and means over [0, T] of the response from
        rest, for periodic forces only (see the module docstring).
    static : bool, keyword-only
        Add the static deflection of a periodic force's mean (see the module docstring).
    as_, fmax : keyword-only
        For a :class:`~harmonic.Recording` excitation (and ``variants`` a mapping
        ``{axis: model}`` for a tri-axial one): its reading, ``"periodic"`` or
        ``"random"`` (default), and the highest frequency used [Hz] (default 1412.5,
        the top of the 1250 Hz band); see :mod:`harmonic.recorded`.

    Returns
    -------
    xarray.Dataset
        dims ``variant``, ``excitation``, ``frequency`` (length 1: the common
        fundamental frequency, NaN if the excitations differ or are random, so that
        :func:`harmonic.compare` works unchanged), ``point``, ``element``,
        ``segment`` (labelled by the segment names), ``line``. Variables ``inertia``, ``loss``, ``elasticity``,
        ``share`` (variant, excitation, frequency, point) [W, %], ``total``,
        ``input_power``, ``a_rms``, ``a_hw``, ``force_rms``, ``integration_error``
        (variant, excitation, frequency), ``absorbed`` (..., element) [W],
        ``absorbed_segment`` (..., segment) [W], ``line_input_power`` (variant,
        excitation, line) [W], ``excitation_amplitude`` (excitation, line); coords
        as :func:`harmonic.sweep` plus ``element_id``, ``element_between``,
        ``element_segment``, ``line_frequency``, ``fundamental``,
        ``harmonics``, ``static_force``, ``quantity``, ``excitation_kind``.

    Examples
    --------
    >>> from harmonic.excitation import PulseTrain, Sine
    >>> ds = respond("iso10068-z", PulseTrain(500.0, 30.0, 4e-3, harmonics=60))
    >>> float(ds.total.squeeze().round(2)), float(ds.a_hw.squeeze().round(3))
    (7.61, 5.526)
    >>> bool(abs(ds.input_power - ds.absorbed.sum("element")).max() < 1e-12 * ds.input_power.max())
    True
    """
    if not isinstance(static, (bool, np.bool_)):
        raise HarmonicError(f"static must be True or False, got {static!r}")
    from .recording import Recording

    if isinstance(excitation, Recording) or isinstance(variants, Mapping):
        from .recorded import respond_recording

        return respond_recording(respond, variants, excitation, as_=as_, fmax=fmax, tool_mass=tool_mass, window=window,
                                 static=static)
    if as_ is not None or fmax is not None:
        raise HarmonicError("as_ and fmax apply to a Recording excitation only")
    items, param, values = _excitations(excitation)
    window = check_window(window, items)
    models = resolve_variants(variants, tool_mass=tool_mass)
    masses = sorted({m.tool_mass for m in models})
    tool_mass = masses[0] if len(masses) == 1 else [m.tool_mass for m in models]
    V, X = len(models), len(items)
    nmax = max(mm.n for mm in models)
    emax = max(len(mm.elements) for mm in models)
    lines = [_lines(e) for e in items]
    L = max(f.size for f, _ in lines)
    nan = np.nan
    power = {k: np.full((V, X, 1, nmax), nan) for k in (*KINDS, "share")}
    scalars = {k: np.full((V, X, 1), nan) for k in ("total", "input_power", "a_rms", "a_hw", "force_rms",
                                                     "integration_error")}
    absorbed = np.full((V, X, 1, emax), nan)
    by_segment = np.full((V, X, 1, len(SEGMENTS)), nan)
    line_input = np.full((V, X, L), nan)
    seg_of = []
    exact = _exact_pairs(models, items, static, window)
    for i, model in enumerate(models):
        seg = element_segments(model)
        seg_of.append(seg)
        for j, exc in enumerate(items):
            try:
                with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                    r = exact[(i, j)] if (i, j) in exact else \
                        _random(model, exc) if isinstance(exc, RandomBands) else _periodic(model, exc, static)
                    total_and_share(r)
            except np.linalg.LinAlgError:
                raise HarmonicError(f"{model.id or model.name!r}: the dynamic stiffness is singular for "
                                    f"{exc.label!r} (an undamped mode exactly at a frequency of the excitation: "
                                    "give its dampers c > 0)") from None
            n, ne = model.n, len(model.elements)
            for k in (*KINDS, "share"):
                power[k][i, j, 0, :n] = r[k]
            for k in scalars:
                scalars[k][i, j, 0] = r["total"] if k == "total" else \
                    r["error"] if k == "integration_error" else r[k]
            absorbed[i, j, 0, :ne] = r["absorbed"]
            for s, name in enumerate(SEGMENTS):
                mask = np.array([x == name for x in seg])
                if mask.any():
                    by_segment[i, j, 0, s] = r["absorbed"][mask].sum()
            line_input[i, j, :r["line_input"].size] = r["line_input"]
            if not math.isfinite(float(r["total"])):
                raise HarmonicError(f"{model.id or model.name!r}: the response to {exc.label!r} is not finite "
                                    "(an undamped resonance, or a force, mass or frequency beyond double precision)")
    ds = _dataset(models, items, param, values, lines, L, power, scalars, absorbed, by_segment, line_input,
                  seg_of, tool_mass, static, window)
    check_result(ds)                 # no inf, no stray NaN (an overflow or a 0/0 past double precision)
    return ds


def _dataset(models, items, param, values, lines, L, power, scalars, absorbed, by_segment, line_input, seg_of,
             tool_mass, static, window) -> xr.Dataset:
    X = len(items)
    nmax = max(mm.n for mm in models)
    emax = max(len(mm.elements) for mm in models)
    quantities = sorted({e.quantity for e in items})
    unit = UNITS[quantities[0]] if len(quantities) == 1 else "N (force) or m/s^2 (acceleration), see quantity"
    f0 = np.array([float(e.fundamental) for e in items])
    common = f0[0] if np.all(f0 == f0[0]) else np.nan
    labels = [e.label for e in items]
    if len(set(labels)) < len(labels):
        labels = [f"{lab} #{i + 1}" for i, lab in enumerate(labels)]
    line_f = np.full((X, L), np.nan)
    line_a = np.full((X, L), np.nan)
    for j, (f, a) in enumerate(lines):
        line_f[j, :f.size], line_a[j, :a.size] = f, a
    P = ("variant", "excitation", "frequency", "point")
    S = ("variant", "excitation", "frequency")
    long = {"inertia": "RMS power of inertia", "loss": "RMS power of loss",
            "elasticity": "RMS power of elasticity"}
    data = {k: (P, power[k], {"long_name": long[k], "units": "W"}) for k in KINDS}
    data["share"] = (P, power["share"], {"long_name": "Share of the total power at the point (eq. 4.9)",
                                         "units": "%"})
    data["total"] = (S, scalars["total"], {"long_name": "Total RMS power (inertia + loss + elasticity, all points)",
                                           "units": "W"})
    data["input_power"] = (S, scalars["input_power"], {"long_name": "Time-mean input power <F z'_drive>",
                                                       "units": "W"})
    data["absorbed"] = (S + ("element",), absorbed,
                        {"long_name": "Time-mean power absorbed by the element's damper", "units": "W"})
    data["absorbed_segment"] = (S + ("segment",), by_segment,
                                {"long_name": "Time-mean power absorbed by the body segment's elements",
                                 "units": "W"})
    data["a_rms"] = (S, scalars["a_rms"], {"long_name": "RMS acceleration of the drive point (unweighted)",
                                           "units": "m/s^2"})
    data["a_hw"] = (S, scalars["a_hw"], {"long_name": "Wh-weighted RMS acceleration of the drive point "
                                                      "(ISO 5349-1)", "units": "m/s^2"})
    data["force_rms"] = (S, scalars["force_rms"], {"long_name": "RMS of the dynamic force F - F_mean on the drive "
                                                                "point (static feed force excluded, every measure)",
                                                   "units": "N"})
    data["integration_error"] = (S, scalars["integration_error"],
                                 {"long_name": "Estimated relative error of the spectral integrals (random "
                                               "excitation; NaN: exact)", "units": "1"})
    data["line_input_power"] = (("variant", "excitation", "line"), line_input,
                                {"long_name": "Time-mean input power of each harmonic or band", "units": "W"})
    data["excitation_amplitude"] = (("excitation", "line"), line_a,
                                    {"long_name": "Excitation amplitude of each harmonic (|F_k|) or RMS of each "
                                                  "band (sqrt(S df))", "units": unit})
    pad = lambda seq, size: [*seq, *[""] * (size - len(seq))]  # noqa: E731
    coords = {
        "variant": ("variant", [mm.id or mm.name for mm in models], {"long_name": "Model variant"}),
        "excitation": ("excitation", labels, {"long_name": "Excitation"}),
        "frequency": ("frequency", [common], {"long_name": "Fundamental frequency of the excitation (NaN: "
                                                           "differs between excitations, or random)", "units": "Hz"}),
        "point": ("point", np.arange(1, nmax + 1), {"long_name": "Point of reduction (1-based)"}),
        "element": ("element", np.arange(1, emax + 1), {"long_name": "Element (1-based, model file order)"}),
        "point_name": (("variant", "point"), np.array([pad(mm.labels, nmax) for mm in models], dtype=str),
                       {"long_name": "Point of reduction"}),
        "point_id": (("variant", "point"), np.array([pad(mm.point_ids, nmax) for mm in models], dtype=str),
                     {"long_name": "Point id in the model file"}),
        "point_segment": (("variant", "point"),
                          np.array([pad([p.segment or "" for p in mm.points], nmax) for mm in models], dtype=str),
                          {"long_name": "Body segment of the point"}),
        "segment": ("segment", list(SEGMENTS), {"long_name": "Body segment"}),
        "element_id": (("variant", "element"), np.array([pad([e.name for e in mm.elements], emax)
                                                         for mm in models], dtype=str),
                       {"long_name": "Element id in the model file"}),
        "element_between": (("variant", "element"), np.array([pad([f"{e.between[0]}-{e.between[1]}"
                                                                   for e in mm.elements], emax)
                                                              for mm in models], dtype=str),
                            {"long_name": "Ends of the element"}),
        "element_segment": (("variant", "element"), np.array([pad(list(s), emax) for s in seg_of], dtype=str),
                            {"long_name": "Body segment of the element (end nearer the drive point; provisional "
                                          "rule, see harmonic.quantities.element_segments)"}),
        "model_name": ("variant", [mm.name for mm in models], {"long_name": "Model"}),
        "drive_point": ("variant", [mm.drive_index + 1 for mm in models], {"long_name": "Drive point (1-based)"}),
        "excitation_kind": ("excitation", [_kind(e) for e in items], {"long_name": "Kind of excitation"}),
        "quantity": ("excitation", [e.quantity for e in items],
                     {"long_name": "Prescribed quantity on the drive point (force or acceleration)"}),
        "fundamental": ("excitation", f0, {"long_name": "Fundamental frequency (NaN: random)", "units": "Hz"}),
        "harmonics": ("excitation", [0 if isinstance(e, RandomBands) else int(e.coefficients()[0].size)
                                     for e in items],
                      {"long_name": "Harmonics of the spectrum outputs (exact pulse trains of a force: not a "
                                    "truncation; 0: random)"}),
        "static_force": ("excitation", [float(e.mean) if e.quantity == "force" else 0.0 for e in items],
                         {"long_name": "Mean of the force: static feed force "
                                       f"({'included' if static else 'excluded from the vibration'})",
                          "units": "N"}),
        "line_frequency": (("excitation", "line"), line_f,
                           {"long_name": "Frequency of the harmonic, or geometric centre of the band", "units": "Hz"}),
    }
    if param is not None:
        name = param if param not in ("frequency", "line", "point", "element", "segment", "axis", "variant") \
            else f"excitation_{param}"
        unit_p = type(items[0]).UNITS_OF.get(param, UNITS[items[0].quantity])
        coords[name] = ("excitation", values, {"long_name": f"{type(items[0]).__name__}.{param}", "units": unit_p})
    measure = {"measure": "steady",
               "measure_description": ("steady state: RMS over one period of the periodic response (periodic "
                                       "excitation; pulse trains of a force exact) or stationary statistics (random)")}
    if window is not None:
        measure = {"measure": "window", "window": window, "window_units": "s",
                   "measure_description": f"window from rest: RMS and means over [0, {window:g}] s of the response "
                                          "started at rest (the Wh filter too)"}
    return xr.Dataset(data, coords=coords, attrs={
        "title": "harmonic: response to an excitation (RMS power distribution, input and absorbed power, a_hw)",
        "tool_mass": tool_mass, "tool_mass_units": "kg",
        **measure,
        "static": "included" if static else "excluded",
        "static_description": ("the mean force (static feed force) " +
                               ("adds the static deflection K^-1 e_d F_mean to the displacement"
                                if static else "is excluded from the vibration; see static_force")),
        "kind": "respond",
        "excitation_description": "; ".join(labels),
        "harmonic_version": __version__,
    })
