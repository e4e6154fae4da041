"""Time-domain simulation from rest, with the RMS powers computed from the time series.

This is the paper's own method (section 4: MATLAB/Simulink, ode113, 300 s from
rest), redone with scipy and independent of :mod:`harmonic`'s closed forms. The
model's matrices come from :meth:`harmonic.Model.matrices`; nothing of
``harmonic.engine.steady``, ``harmonic.engine.products``, ``harmonic.engine.window`` or ``harmonic.sweep``'s
results enters the answer.

Equations
---------
``M z'' + C z' + K z = F0 sin(2 pi f t) e_d`` (eq. 3.1, 3.2) from rest,
``z(0) = z'(0) = 0``, with the tool mass on the drive point d. The powers at
point j (eq. 4.2-4.7; user guide: Steady state) use the diagonal coefficients of row j:

- inertia     ``p_I,j = m_j z''_j z'_j``
- loss        ``p_L,j = C_jj z'_j^2``
- elasticity  ``p_E,j = K_jj z_j z'_j``

and the paper reports ``RMS_[a,b] p = sqrt( (1/(b-a)) int_a^b p(t)^2 dt )``.

With ``flows=True`` the simulation also integrates the true power flows
(user guide: Biodynamic quantities) from its own time series: the input power ``F(t) z'_d(t)`` and
the power dissipated in each element's damper, ``c_e (z'_a - z'_b)^2`` (b the
ground: ``z'_b = 0``), whose time means over the late window (whole periods after
settling) are the steady values, and whose means over ``[0, T]`` satisfy the energy
balance from rest, ``T (mean input - sum mean absorbed) = E(T)``, the kinetic plus
elastic energy ``z'^T M z' / 2 + z^T K z / 2`` stored at ``T``.

Scaled state and quadrature states
----------------------------------
Each point is scaled by its own amplitude ``s_j`` (the modulus of the
steady-state amplitude, from one ``numpy.linalg.solve`` of
``(K - w^2 M + i w C) s = F``; it only sets the scale of the tolerances):
``x_j = z_j / s_j``, ``u_j = z'_j / (w s_j)``, so

    x' = w u,     u' = g sin(w t) - D [x; u],
    D = diag(1/(m w s)) [K diag(s), C diag(w s)],   g = F / (m w s),

and the normalised powers are ``u' u / w``, ``u^2`` and ``x u`` (physical power
= ``m w^3 s^2``, ``C_jj w^2 s^2``, ``K_jj w s^2`` times these). The state is
augmented by one quadrature state per point and kind, ``q' = p_hat^2``, so the
solver integrates the squares at its own tolerance, as Simulink's integrator
blocks do; ``RMS_[0,T] p = P sqrt(q(T) / T)``. Whole batches of cases (variants x
frequencies, each an independent linear system) are carried in one state vector;
the operator ``D`` is block-diagonal (sparse).

The flows get quadrature states of their own (no squares: the means are wanted):
``r_e' = (G u)_e^2`` with ``G = B diag(s) / max_j |B_ej| s_j`` (B the incidence
matrix), physical ``c_e w^2 max_j(|B_ej| s_j)^2 r_e``, and ``r_in' = sin(w t) u_d``,
physical ``F0 w s_d r_in``; mean over a window = physical / its length.

Quadrature error: the q equations have no feedback, so their error is the sum of
the local errors of the steps (each within ``atol + rtol |q|``) plus the effect of
the state error, itself held to the tolerance. Measured (``reports/validation.md``):
with ``settings="tight"`` (DOP853, rtol = atol = 1e-10 on the scaled state) the RMS
powers of the paper's 20 cases over 300 s agree with the closed form to 3.8e-10
relative at worst (window and steady state), and moving rtol by a factor 10
either way changes them by less than 5e-9; with ``settings="paper"`` (LSODA,
rtol 1e-3, steps 1e-4..1e-3 s) a point's RMS power is off by up to 4e-2 (a far
point's elasticity at 90 Hz), a case total by up to 1e-2.

Late window
-----------
The free modes decay as ``exp(-sigma t)``, ``sigma`` the smallest ``-Re`` of the
eigenvalues of the state matrix. The late window is the last whole number of
periods of the forcing inside ``[t_settle, T]``, ``t_settle = 30 / sigma``
(``exp(-30) = 1e-13``) rounded up to 0.1 s; its RMS is the steady state (checked
against ``harmonic.sweep(window=None)`` by :func:`validation.crosscheck`). If T is
shorter than that, the late window is the second half of the run, which has not
settled: the ``settled`` flag is False and an :class:`UnsettledWarning` says so. The
solver is restarted exactly at the late-window start, where the case's quadrature
states are stored and reset, so the late mean squares are integrated on their own
(no cancellation against the transient's integral) and both windows come from
solver states, not interpolation.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from harmonic import HarmonicError, Model, __version__
from harmonic.engine.products import KINDS
from harmonic.sweep import _check_scalar, check_frequency, resolve_variants

__all__ = ["Settings", "TIGHT", "PAPER", "SETTINGS", "SETTLE", "resolve_settings", "simulate", "default_times",
           "UnsettledWarning"]


class UnsettledWarning(UserWarning):
    """A case whose run is shorter than its settling time: its late window is not the steady state."""

#: Decay exponent ``sigma t`` after which the late window may start (``exp(-30) = 9e-14``).
SETTLE = 30.0

#: Batches of up to this many points use a dense operator D (faster matvec than CSR at this size).
DENSE = 256

_METHODS = ("DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA")


@dataclass(frozen=True)
class Settings:
    """ODE solver settings of a simulation.

    Parameters
    ----------
    name : str
        Label used in reports (``"tight"``, ``"paper"``).
    method : str
        A :mod:`scipy.integrate` ``OdeSolver``: ``"DOP853"``, ``"RK45"``, ``"RK23"``,
        ``"Radau"``, ``"BDF"`` or ``"LSODA"``.
    rtol : float
        Relative tolerance.
    atol : float
        Absolute tolerance on the scaled state, i.e. relative to each point's
        steady-state amplitude (like Simulink's ``auto`` absolute tolerance,
        ``RelTol * max|x|``). The quadrature states get ``atol / w``.
    max_step : float
        Largest step [s] (``inf``: no limit).
    min_step : float
        Smallest step [s] (LSODA only; 0: no limit).
    batch : bool
        Carry all cases in one ODE state (True), or integrate each case alone
        (False, as the paper did: the solver's step choice then depends on that
        case only).
    description : str
        One line for reports.

    Examples
    --------
    >>> Settings("loose", "RK45", rtol=1e-6, atol=1e-6).max_step
    inf
    """

    name: str
    method: str
    rtol: float
    atol: float
    max_step: float = math.inf
    min_step: float = 0.0
    batch: bool = True
    description: str = ""

    def __post_init__(self):
        if self.method not in _METHODS:
            raise HarmonicError(f"settings.method must be one of {', '.join(_METHODS)}, got {self.method!r}")
        for field in ("rtol", "atol", "max_step"):
            v = getattr(self, field)
            if not (isinstance(v, (int, float)) and v > 0 and not math.isnan(v)):
                raise HarmonicError(f"settings.{field} must be > 0, got {v!r}")
        if not (isinstance(self.min_step, (int, float)) and 0 <= self.min_step < self.max_step):
            raise HarmonicError(f"settings.min_step must be >= 0 and below max_step, got {self.min_step!r}")


#: Converged: 8th-order Dormand-Prince with rtol = atol = 1e-10 on the scaled state (RMS error <= 4e-10 over 300 s;
#: rtol 1e-9 or 1e-11 moves the results by < 5e-9), all cases in one batch.
TIGHT = Settings("tight", "DOP853", rtol=1e-10, atol=1e-10, batch=True,
                 description="DOP853 (8th-order Dormand-Prince), rtol = atol = 1e-10 on the amplitude-scaled "
                             "state, all cases in one batched ODE state")

#: The paper's solver (section 4): an Adams method (ode113 there, LSODA here, which stays on its Adams branch for
#: these non-stiff systems), tolerance 1e-3, steps between 1e-4 and 1e-3 s, each case integrated alone.
PAPER = Settings("paper", "LSODA", rtol=1e-3, atol=1e-3, max_step=1e-3, min_step=1e-4, batch=False,
                 description="LSODA (Adams branch, as MATLAB ode113 in the paper), rtol = 1e-3, atol = 1e-3 x "
                             "amplitude (Simulink 'auto'), steps 1e-4..1e-3 s, each case alone")

#: The named settings.
SETTINGS = {"tight": TIGHT, "paper": PAPER}


def resolve_settings(settings: str | Settings) -> Settings:
    """A :class:`Settings` from its name (``"tight"``, ``"paper"``) or itself.

    Examples
    --------
    >>> resolve_settings("paper").method
    'LSODA'
    """
    if isinstance(settings, Settings):
        return settings
    if isinstance(settings, str) and settings in SETTINGS:
        return SETTINGS[settings]
    raise HarmonicError(f"settings must be one of {', '.join(SETTINGS)} or a validation.Settings, got {settings!r}")


# ----------------------------------------------------------------------------- one case's arrays
@dataclass(frozen=True)
class _Case:
    """One (model, frequency) case: arrays over its n points."""

    model: Model
    frequency: float
    m: np.ndarray       # (n,) diagonal of M [kg], tool mass on the drive point
    C: np.ndarray       # (n, n) [N s/m]
    K: np.ndarray       # (n, n) [N/m]
    F: np.ndarray       # (n,) force amplitude [N]
    s: np.ndarray       # (n,) amplitude scale [m]
    sigma: float        # slowest decay rate of the free modes [1/s]

    @property
    def omega(self) -> float:
        return 2.0 * np.pi * self.frequency


def _cases(model: Model, frequencies: np.ndarray, force: float) -> list[_Case]:
    """The cases of one model at all frequencies (scales by one batched ``numpy.linalg.solve``)."""
    M, C, K = model.matrices()
    m = np.diag(M).copy()
    n = m.size
    F = np.zeros(n)
    F[model.drive_index] = force
    w = 2.0 * np.pi * frequencies[:, None, None]
    dyn = K[None] - w**2 * M[None] + 1j * w * C[None]                      # (nf, n, n)
    amp = np.abs(np.linalg.solve(dyn, np.broadcast_to(F.astype(complex), (len(frequencies), n))[..., None])[..., 0])
    amp = np.maximum(amp, 1e-9 * amp.max(axis=-1, keepdims=True))          # (nf, n)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K / m[:, None], -C / m[:, None]]])
    sigma = float(-np.linalg.eigvals(A).real.max())
    if not sigma > 0:
        raise HarmonicError(f"variant {model.id or model.name!r}: a free mode is undamped (decay rate {sigma:g} 1/s);"
                            " the response from rest never settles")
    return [_Case(model, float(f), m, C, K, F, amp[i], sigma) for i, f in enumerate(frequencies)]


def _late_start(case: _Case, duration: float, late_start: float | None) -> float:
    """Start of the late window: the last whole periods in [t_settle, duration] [s]."""
    settle = math.ceil(10.0 * SETTLE / case.sigma - 1e-6) / 10.0 if late_start is None else late_start
    f = case.frequency
    periods = math.floor((duration - settle) * f + 1e-9)
    if periods < 1:
        periods = max(1, math.floor(duration * f / 2.0))
    return duration - periods / f


# ----------------------------------------------------------------------------- the batched system
@dataclass(frozen=True)
class _Flows:
    """The power-flow quadratures of a batch (module docstring): E elements and one input per case."""

    G: object               # (E, N): normalised relative velocity of each element's ends, G u
    Pabs: np.ndarray        # (E,) scale c_e w^2 max(|B| s)^2 [W]
    drive: np.ndarray       # (cases,) batch index of each case's drive point
    w: np.ndarray           # (cases,) angular frequency [rad/s]
    Pin: np.ndarray         # (cases,) scale F0 w s_d [W]
    elements: np.ndarray    # (cases + 1,) first element of each case

    @property
    def R(self) -> int:
        return int(self.elements[-1]) + self.w.size


@dataclass(frozen=True)
class _Batch:
    """Several cases in one ODE state ``y = [x (N), u (N), q_I (N), q_L (N), q_E (N), r (R)]``, N points in all.

    ``r``: the power-flow quadratures (:class:`_Flows`), R = 0 without ``flows``.
    """

    cases: tuple[_Case, ...]
    offsets: np.ndarray     # (cases + 1,) first point of each case
    w: np.ndarray           # (N,) angular frequency of the point's case [rad/s]
    g: np.ndarray           # (N,) forcing coefficient F/(m w s)
    D: object               # (N, 2N), dense or scipy.sparse CSR: u' = g sin(w t) - D [x; u]
    P: np.ndarray           # (3, N) power scales m w^3 s^2, C_jj w^2 s^2, K_jj w s^2 [W]
    s: np.ndarray           # (N,) amplitude scale [m]
    flows: _Flows | None = None

    @property
    def N(self) -> int:
        return int(self.offsets[-1])

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """``y'`` (5N + R,) of the scaled equations of motion and the quadrature states."""
        N = self.N
        x, u = y[:N], y[N:2 * N]
        out = np.empty_like(y)
        du = out[N:2 * N]
        np.multiply(self.g, np.sin(self.w * t), out=du)
        du -= self.D @ y[:2 * N]
        np.multiply(self.w, u, out=out[:N])
        p = out[2 * N:5 * N].reshape(3, N)
        np.multiply(du, u, out=p[0])
        p[0] /= self.w
        np.multiply(u, u, out=p[1])
        np.multiply(x, u, out=p[2])
        np.square(p, out=p)
        if self.flows is not None:
            fl, E = self.flows, int(self.flows.elements[-1])
            out[5 * N:5 * N + E] = np.square(fl.G @ u)
            np.multiply(np.sin(fl.w * t), u[fl.drive], out=out[5 * N + E:])
        return out

    def powers(self, t: np.ndarray, y: np.ndarray) -> dict[str, np.ndarray]:
        """Instantaneous powers [W] (3 x (S, N)) and displacement [m] at sample times t (S,), states y (S, 5N)."""
        N = self.N
        x, u = y[:, :N], y[:, N:2 * N]
        du = self.g * np.sin(self.w * t[:, None]) - (self.D @ y[:, :2 * N].T).T
        return {"inertia": self.P[0] * du * u / self.w, "loss": self.P[1] * u * u,
                "elasticity": self.P[2] * x * u, "displacement": self.s * x}

    @property
    def R(self) -> int:
        """Number of power-flow quadrature states."""
        return 0 if self.flows is None else self.flows.R

    def late_of_states(self, late: np.ndarray) -> np.ndarray:
        """The late-window start of the case of every quadrature state (3N + R,), from ``late`` (cases,)."""
        per_point = np.repeat(late, np.diff(self.offsets))
        out = [np.tile(per_point, 3)]
        if self.flows is not None:
            out += [np.repeat(late, np.diff(self.flows.elements)), late]
        return np.concatenate(out)

    def atol(self, settings: Settings) -> np.ndarray:
        """Absolute tolerances (5N + R,): ``atol`` on the scaled state, ``atol / w`` on the quadratures."""
        N = self.N
        out = np.full(5 * N + self.R, settings.atol)
        out[2 * N:5 * N] = np.tile(settings.atol / self.w, 3)
        if self.flows is not None:
            fl = self.flows
            out[5 * N:] = settings.atol / np.concatenate([np.repeat(fl.w, np.diff(fl.elements)), fl.w])
        return out


def _flows(cases: Sequence[_Case], offsets: np.ndarray, s: np.ndarray):
    """The :class:`_Flows` of a batch: G (E, N) from each case's incidence matrix and amplitude scales."""
    from scipy import sparse

    blocks, Pabs, drive, Pin = [], [], [], []
    for c, lo in zip(cases, offsets[:-1]):
        B = np.abs(c.model.incidence()) * c.s                       # |B_ej| s_j  (e, n)
        norm = B.max(axis=1)
        blocks.append(c.model.incidence() * c.s / norm[:, None])
        Pabs.append(c.model.dampings * (c.omega * norm) ** 2)
        d = c.model.drive_index
        drive.append(lo + d)
        Pin.append(c.F[d] * c.omega * c.s[d])
    elements = np.concatenate([[0], np.cumsum([b.shape[0] for b in blocks])])
    G = sparse.block_diag(blocks, format="csr")
    if G.shape[1] <= DENSE:
        G = G.toarray()
    return _Flows(G, np.concatenate(Pabs), np.array(drive), np.array([c.omega for c in cases]), np.array(Pin),
                  elements)


def _batch(cases: Sequence[_Case], flows: bool = False) -> _Batch:
    from scipy import sparse

    offsets = np.concatenate([[0], np.cumsum([c.m.size for c in cases])])
    w = np.concatenate([np.full(c.m.size, c.omega) for c in cases])
    m = np.concatenate([c.m for c in cases])
    s = np.concatenate([c.s for c in cases])
    F = np.concatenate([c.F for c in cases])
    Cd = np.concatenate([np.diag(c.C) for c in cases])
    Kd = np.concatenate([np.diag(c.K) for c in cases])
    scale = 1.0 / (m * w * s)
    Kb = sparse.block_diag([c.K for c in cases], format="csr")
    Cb = sparse.block_diag([c.C for c in cases], format="csr")
    D = sparse.hstack([sparse.diags(scale) @ Kb @ sparse.diags(s),
                       sparse.diags(scale) @ Cb @ sparse.diags(w * s)], format="csr")
    if D.shape[0] <= DENSE:
        D = D.toarray()
    P = np.stack([m * w**3 * s**2, Cd * w**2 * s**2, Kd * w * s**2])
    return _Batch(tuple(cases), offsets, w, F * scale, D, P, s, _flows(cases, offsets, s) if flows else None)


@dataclass
class _Run:
    """Result of integrating one batch."""

    q_full: np.ndarray       # (3, N) quadratures over [0, T]
    q_late: np.ndarray       # (3, N) quadratures over the late window of each point's case
    r_full: np.ndarray       # (R,) flow quadratures over [0, T]
    r_late: np.ndarray       # (R,) flow quadratures over the late window
    y_end: np.ndarray        # (2N,) scaled state [x; u] at T
    steps: int
    nfev: int
    seconds: float
    samples: np.ndarray | None = None   # (S, 5N) states at the sample times, q over [0, t]


def _integrate(batch: _Batch, settings: Settings, duration: float, late: np.ndarray,
               times: np.ndarray | None, bar) -> _Run:
    """Integrate one batch over [0, duration], restarting at the late-window starts ``late`` (cases,).

    At a case's late start its quadrature states are stored and reset to 0, so the
    late window's mean squares are integrated on their own (no cancellation
    against the start-up transient's large integral).
    """
    import scipy.integrate as si

    solver_class = getattr(si, settings.method)
    N, R = batch.N, batch.R
    y = np.zeros(5 * N + R)
    atol = batch.atol(settings)
    options = {"rtol": settings.rtol, "atol": atol, "max_step": settings.max_step}
    if settings.method == "LSODA" and settings.min_step > 0:
        options["min_step"] = settings.min_step
    late_states = batch.late_of_states(late)
    nodes = sorted({0.0, duration, *(float(t) for t in late)})
    q_before = np.zeros(3 * N + R)
    samples = None if times is None else np.zeros((times.size, 5 * N + R))   # samples at t = 0 stay the rest state
    steps = nfev = 0
    shown = 0.0
    start = time.perf_counter()
    for a, b in zip(nodes[:-1], nodes[1:]):
        solver = solver_class(batch.rhs, a, y, b, **options)
        while solver.status == "running":
            t_old = solver.t
            message = solver.step()
            if solver.status == "failed":
                raise RuntimeError(f"{settings.method} failed at t = {solver.t:g} s: {message}")
            steps += 1
            if times is not None:
                lo, hi = np.searchsorted(times, (t_old, solver.t), side="right")
                if hi > lo:
                    samples[lo:hi] = solver.dense_output()(times[lo:hi]).T
            if bar is not None and solver.t - shown >= 0.01 * duration:
                bar.update(solver.t - shown)
                shown = solver.t
        nfev += solver.nfev
        y = solver.y.copy()
        here = np.isclose(late_states, b, rtol=0, atol=1e-12) & (b < duration)
        q = y[2 * N:]
        q_before[here] = q[here]
        q[here] = 0.0
    if bar is not None:                                  # land exactly on the batch's end (no float drift)
        bar.n = round(bar.n + duration - shown, 6)
        bar.refresh()
    if times is not None:
        after = times[:, None] > late_states[None, :]                       # (S, 3N + R)
        samples[:, 2 * N:] += np.where(after, q_before[None], 0.0)
    late_q = y[2 * N:]
    full = q_before + late_q
    return _Run(full[:3 * N].reshape(3, N), late_q[:3 * N].reshape(3, N), full[3 * N:], late_q[3 * N:],
                y[:2 * N].copy(), steps, nfev, time.perf_counter() - start, samples)


def default_times(duration: float, fmax: float) -> np.ndarray:
    """Sample times for ``series=True`` [s]: 32 per period of ``fmax`` over the first 3 s and the last 0.5 s,
    plus 1000 over the whole run.

    Examples
    --------
    >>> t = default_times(10.0, 5.0)
    >>> float(t[0]), float(t[-1]), bool(np.all(np.diff(t) > 0))
    (0.0, 10.0, True)
    """
    head, tail = min(duration, 3.0), min(duration, 0.5)
    nhead = int(min(20000, math.ceil(32 * fmax * head))) + 1
    ntail = int(min(5000, math.ceil(32 * fmax * tail))) + 1
    return np.unique(np.concatenate([np.linspace(0.0, head, nhead), np.linspace(duration - tail, duration, ntail),
                                     np.linspace(0.0, duration, 1001)]))


def _flow_means(batch: _Batch, run: _Run, duration: float, late: np.ndarray, group: Sequence[int], F: int,
                out: dict) -> None:
    """Fill ``out`` (the flow arrays of :func:`simulate`) from one batch's flow quadratures and end state."""
    fl = batch.flows
    E = int(fl.elements[-1])
    absorbed_full, absorbed_late = run.r_full[:E] * fl.Pabs, run.r_late[:E] * fl.Pabs        # [J]
    input_full, input_late = run.r_full[E:] * fl.Pin, run.r_late[E:] * fl.Pin
    N = batch.N
    z, v = batch.s * run.y_end[:N], batch.w * batch.s * run.y_end[N:]
    for pos, i in enumerate(group):
        vi, fi = divmod(i, F)
        c = batch.cases[pos]
        es = slice(fl.elements[pos], fl.elements[pos + 1])
        ps = slice(batch.offsets[pos], batch.offsets[pos + 1])
        window = duration - late[pos]
        out["absorbed_mean"][vi, fi, :es.stop - es.start] = absorbed_full[es] / duration
        out["absorbed_late"][vi, fi, :es.stop - es.start] = absorbed_late[es] / window
        out["input_power_mean"][vi, fi] = input_full[pos] / duration
        out["input_power_late"][vi, fi] = input_late[pos] / window
        out["stored_energy"][vi, fi] = 0.5 * (c.m @ v[ps] ** 2 + z[ps] @ c.K @ z[ps])


# ----------------------------------------------------------------------------- the public function
_LONG = {"inertia": "RMS power of inertia", "loss": "RMS power of loss", "elasticity": "RMS power of elasticity"}


def simulate(variant, frequency: Iterable[float] | float, duration: float, *, force: float = 200.0,
             tool_mass: float = 6.0, settings: str | Settings = "tight", series: bool | Iterable[float] = False,
             late_start: float | None = None, progress: bool | None = None, flows: bool = False) -> xr.Dataset:
    """Integrate the equations of motion from rest and take the RMS powers from the time series.

    Parameters
    ----------
    variant : "all", str, path, Model or list of them
        As for :func:`harmonic.sweep` (catalog names, model files, Models).
    frequency : float or sequence of float
        Frequencies f of the sine force [Hz], each > 0. Every (variant, frequency)
        pair is a case.
    duration : float
        Length T of the simulation from rest [s] (the paper: 300 s).
    force : float, keyword-only
        Force amplitude F0 on the drive point [N] (paper: 200 N).
    tool_mass : float, keyword-only
        Tool mass on the drive point [kg] (paper: 6 kg).
    settings : {"tight", "paper"} or Settings, keyword-only
        Solver settings: :data:`TIGHT` (converged) or :data:`PAPER` (the paper's).
    series : bool or sequence of float, keyword-only
        Also return the time series: True at :func:`default_times`, or at the
        given times [s] in ``[0, duration]``.
    late_start : float, keyword-only
        Earliest start of the late window [s] (default: ``30 / sigma``, see the
        module docstring).
    progress : bool or None, keyword-only
        A tqdm progress bar (on stderr) in simulated seconds, shown only when
        stderr is a terminal and the run has taken 2 s: None (the default) or
        True; False: never. A pipe or a file never gets bar lines.
    flows : bool, keyword-only
        Also integrate the input power and the power absorbed in every element's
        damper (see the module docstring).

    Returns
    -------
    xarray.Dataset
        Dims ``variant``, ``frequency`` [Hz], ``point`` (as :func:`harmonic.sweep`;
        NaN where a variant has fewer points), and with ``series`` also ``time`` [s].

        - ``inertia``, ``loss``, ``elasticity`` (variant, frequency, point) [W]: RMS
          over ``[0, duration]``; ``total`` (variant, frequency) [W]; ``share`` [%];
        - ``inertia_late`` ... ``total_late``: RMS over the late window (steady state);
        - ``late_start`` (variant, frequency) [s]; ``transient_left``
          (variant, frequency): ``exp(-sigma late_start)``; ``settled`` (variant,
          frequency): whether the late window starts after ``t_settle``, so that it
          is the steady state (if not, an :class:`UnsettledWarning` says so: the run
          is too short for that case);
        - ``steps``, ``nfev`` (variant, frequency): solver steps and right-hand-side
          calls of the batch carrying the case; ``wall_time`` [s]: the batch's
          time divided by its cases;
        - with ``series``: ``displacement_t`` [m], ``inertia_t`` ... [W]
          (variant, frequency, point, time), the instantaneous values, and
          ``inertia_rms_t`` ... [W], the running RMS over ``[0, t]``;
        - with ``flows`` (dim ``element``, 1-based, coord ``element_id``):
          ``input_power_late``, ``input_power_mean`` (variant, frequency) [W], the
          time mean of ``F z'_d`` over the late window and over ``[0, T]``;
          ``absorbed_late``, ``absorbed_mean`` (variant, frequency, element) [W],
          the same for each element's damper; ``stored_energy`` (variant, frequency)
          [J], ``z'^T M z' / 2 + z^T K z / 2`` at ``T``.

        Attrs: ``force_amplitude``, ``tool_mass``, ``measure`` (``"window"``),
        ``window`` [s], ``settings`` and the solver settings, ``batches``,
        ``wall_time`` [s], ``harmonic_version``.

    Examples
    --------
    One mass on a spring and damper, 5 s at 10 Hz:

    >>> from harmonic import Element, Model, Point
    >>> osc = Model(name="osc", id="osc", drive="z1", points=(Point("z1", "mass", 1.0),),
    ...             elements=(Element(("ground", "z1"), k=4000.0, c=20.0),))
    >>> ds = simulate(osc, 10.0, 5.0, force=1.0, tool_mass=0.0)
    >>> float(ds.loss_late.squeeze().round(6))          # c w^2 |Z|^2 sqrt(3/8), |Z| = 1/|k - m w^2 + i c w|
    0.030566
    >>> float(ds.late_start.squeeze())
    3.0

    The power flows (``flows=True``): the damper's mean power over the late window
    is ``c w^2 |Z|^2 / 2`` and equals the mean input power:

    >>> ds = simulate(osc, 10.0, 5.0, force=1.0, tool_mass=0.0, flows=True)
    >>> round(float(ds.absorbed_late.squeeze()), 6), round(float(ds.input_power_late.squeeze()), 6)
    (0.024957, 0.024957)
    """
    settings = resolve_settings(settings)
    f = check_frequency(frequency)
    duration = _check_scalar(duration, "duration", allow_zero=False)
    force = _check_scalar(force, "force", allow_zero=False)
    tool_mass = _check_scalar(tool_mass, "tool_mass", allow_zero=True)
    if late_start is not None:
        late_start = _check_scalar(late_start, "late_start", allow_zero=True)
        if not late_start < duration:
            raise HarmonicError(f"late_start must be in [0, duration) s, got {late_start!r}")
    times = None
    if series is not False:
        times = default_times(duration, float(f.max())) if series is True else np.asarray(series, dtype=float)
        if times.ndim != 1 or times.size == 0 or not np.all(np.isfinite(times)) \
                or times.min() < 0 or times.max() > duration:
            raise HarmonicError(f"series times must be a 1-D list within [0, duration = {duration:g}] s")
        times = np.unique(times)
    models = resolve_variants(variant, tool_mass=tool_mass)
    cases = [c for model in models for c in _cases(model, f, force)]   # variant-major: index i*F + k
    late = np.array([_late_start(c, duration, late_start) for c in cases])
    groups = [list(range(len(cases)))] if settings.batch else [[i] for i in range(len(cases))]

    from tqdm.auto import tqdm

    bar = tqdm(total=duration * len(groups), unit="s", desc=f"simulate ({settings.name})", file=sys.stderr,
               disable=None if progress or progress is None else True, delay=2.0, mininterval=0.5,
               bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s simulated [{elapsed}<{remaining}]")
    V, F, nmax = len(models), f.size, max(m.n for m in models)
    dims = ("variant", "frequency", "point")
    rms = {k: np.full((V, F, nmax), np.nan) for k in KINDS}
    rms_late = {k: np.full((V, F, nmax), np.nan) for k in KINDS}
    info = {k: np.zeros((V, F)) for k in ("steps", "nfev", "wall_time")}
    emax = max(len(m.elements) for m in models)
    flow = {k: np.full((V, F), np.nan) for k in ("input_power_late", "input_power_mean", "stored_energy")}
    flow |= {k: np.full((V, F, emax), np.nan) for k in ("absorbed_late", "absorbed_mean")}
    ts = None
    if times is not None:
        ts = {k: np.full((V, F, nmax, times.size), np.nan) for k in (*KINDS, "displacement")}
        ts |= {f"{k}_rms": np.full((V, F, nmax, times.size), np.nan) for k in KINDS}
    total_time = 0.0
    try:
        for group in groups:
            batch = _batch([cases[i] for i in group], flows)
            run = _integrate(batch, settings, duration, late[group], times, bar)
            if flows:
                _flow_means(batch, run, duration, late[group], group, F, flow)
            total_time += run.seconds
            sq_end = run.q_full * batch.P ** 2 / duration                 # mean squares over [0, T] (3, N)
            window_late = np.repeat(duration - late[group], np.diff(batch.offsets))
            sq_late = run.q_late * batch.P ** 2 / window_late
            if times is not None:
                inst = batch.powers(times, run.samples)
                with np.errstate(invalid="ignore", divide="ignore"):
                    running = np.sqrt(run.samples[:, 2 * batch.N:5 * batch.N].reshape(times.size, 3, batch.N)
                                      * batch.P ** 2 / times[:, None, None])
                running[times == 0] = 0.0
            for pos, i in enumerate(group):
                vi, fi = divmod(i, F)
                sl = slice(batch.offsets[pos], batch.offsets[pos + 1])
                n = sl.stop - sl.start
                for r, k in enumerate(KINDS):
                    rms[k][vi, fi, :n] = np.sqrt(sq_end[r, sl])
                    rms_late[k][vi, fi, :n] = np.sqrt(sq_late[r, sl])
                info["steps"][vi, fi] = run.steps
                info["nfev"][vi, fi] = run.nfev
                info["wall_time"][vi, fi] = run.seconds / len(group)
                if times is not None:
                    for k in (*KINDS, "displacement"):
                        ts[k][vi, fi, :n] = inst[k][:, sl].T
                    for r, k in enumerate(KINDS):
                        ts[f"{k}_rms"][vi, fi, :n] = running[:, r, sl].T
    finally:
        bar.close()

    def totals(p):
        per_point = sum(p[k] for k in KINDS)
        total = np.nansum(per_point, axis=-1)
        return per_point, total

    per_point, total = totals(rms)
    _, total_late = totals(rms_late)
    share = 100.0 * per_point / total[..., None]
    late_vf = late.reshape(V, F)
    sigma = np.array([c.sigma for c in cases]).reshape(V, F)
    window_note = f"over [0, {duration:g}] s from rest"
    data = {k: (dims, rms[k], {"long_name": f"{_LONG[k]} {window_note} (numeric)", "units": "W"}) for k in KINDS}
    settled = sigma * late_vf >= SETTLE * (1.0 - 1e-9)            # the late window starts after t_settle
    if not settled.all():
        v, k = np.argwhere(~settled)[0]
        warnings.warn(f"{models[v].id or models[v].name} at {f[k]:g} Hz has not settled in {duration:g} s (the "
                      f"transient decays to exp(-30) only after {SETTLE / sigma[v, k]:.3g} s): its late window is "
                      "not the steady state; simulate longer", UnsettledWarning, stacklevel=2)
    data |= {f"{k}_late": (dims, rms_late[k], {"long_name": f"{_LONG[k]} over the late window (numeric; the steady "
                                                            "state where settled)", "units": "W"}) for k in KINDS}
    data["settled"] = (("variant", "frequency"), settled,
                       {"long_name": "Late window after t_settle = 30 / sigma: its RMS is the steady state",
                        "units": "1"})
    pair = ("variant", "frequency")
    data |= {
        "total": (pair, total, {"long_name": f"Total RMS power {window_note} (numeric)", "units": "W"}),
        "total_late": (pair, total_late, {"long_name": "Total RMS power over the late window (numeric)",
                                          "units": "W"}),
        "share": (dims, share, {"long_name": "Share of the total power at the point (eq. 4.9)", "units": "%"}),
        "late_start": (pair, late_vf, {"long_name": "Start of the late window (whole periods to the end)",
                                       "units": "s"}),
        "transient_left": (pair, np.exp(-sigma * late_vf),
                           {"long_name": "Decay factor exp(-sigma t) of the slowest free mode at the late start",
                            "units": "1"}),
        "decay_rate": (pair, sigma, {"long_name": "Decay rate sigma of the slowest free mode", "units": "1/s"}),
        "steps": (pair, info["steps"].astype(int), {"long_name": "Solver steps of the batch", "units": "1"}),
        "nfev": (pair, info["nfev"].astype(int), {"long_name": "Right-hand-side evaluations of the batch",
                                                  "units": "1"}),
        "wall_time": (pair, info["wall_time"], {"long_name": "Wall time per case (batch time / cases)",
                                                "units": "s"}),
    }
    if flows:
        data |= {
            "input_power_late": (pair, flow["input_power_late"], {
                "long_name": "Input power F dz_drive/dt, time mean over the late window (numeric)", "units": "W"}),
            "input_power_mean": (pair, flow["input_power_mean"], {
                "long_name": f"Input power F dz_drive/dt, time mean {window_note} (numeric)", "units": "W"}),
            "absorbed_late": (("variant", "frequency", "element"), flow["absorbed_late"], {
                "long_name": "Power absorbed in the element's damper, time mean over the late window (numeric)",
                "units": "W"}),
            "absorbed_mean": (("variant", "frequency", "element"), flow["absorbed_mean"], {
                "long_name": f"Power absorbed in the element's damper, time mean {window_note} (numeric)",
                "units": "W"}),
            "stored_energy": (pair, flow["stored_energy"], {
                "long_name": "Kinetic plus elastic energy at the end of the run (numeric)", "units": "J"}),
        }
    coords = {
        "variant": ("variant", [m.id or m.name for m in models], {"long_name": "Model variant"}),
        "frequency": ("frequency", f, {"long_name": "Excitation frequency", "units": "Hz"}),
        "point": ("point", np.arange(1, nmax + 1), {"long_name": "Point of reduction (1-based)"}),
        "point_name": (("variant", "point"), np.array([[*m.labels, *[""] * (nmax - m.n)] for m in models], dtype=str),
                       {"long_name": "Point of reduction"}),
        "point_id": (("variant", "point"), np.array([[*m.point_ids, *[""] * (nmax - m.n)] for m in models],
                                                    dtype=str), {"long_name": "Point id in the model file"}),
        "point_segment": (("variant", "point"),
                          np.array([[*(p.segment or "" for p in m.points), *[""] * (nmax - m.n)] for m in models],
                                   dtype=str), {"long_name": "Body segment of the point"}),
        "model_name": ("variant", [m.name for m in models], {"long_name": "Model"}),
        "drive_point": ("variant", [m.drive_index + 1 for m in models], {"long_name": "Drive point (1-based)"}),
    }
    if flows:
        coords["element"] = ("element", np.arange(1, emax + 1), {"long_name": "Element (1-based, model-file order)"})
        coords["element_id"] = (("variant", "element"),
                                np.array([[*(e.name for e in m.elements), *[""] * (emax - len(m.elements))]
                                          for m in models], dtype=str).reshape(V, emax),
                                {"long_name": "Element name in the model file"})
    if times is not None:
        coords["time"] = ("time", times, {"long_name": "Time from rest", "units": "s"})
        tdims = (*dims, "time")
        data["displacement_t"] = (tdims, ts["displacement"], {"long_name": "Displacement z(t)", "units": "m"})
        for k in KINDS:
            data[f"{k}_t"] = (tdims, ts[k], {"long_name": f"Instantaneous power of {k}", "units": "W"})
            data[f"{k}_rms_t"] = (tdims, ts[f"{k}_rms"], {"long_name": f"Running RMS power of {k} over [0, t]",
                                                          "units": "W"})
    attrs = {
        "title": "validation: RMS powers from a time-domain simulation from rest",
        "force_amplitude": force, "force_amplitude_units": "N",
        "tool_mass": tool_mass, "tool_mass_units": "kg",
        "measure": "window", "window": duration, "window_units": "s",
        "measure_description": f"numeric: RMS {window_note} of the simulated response",
        **{f"solver_{k}": (v if not isinstance(v, bool) else int(v))
           for k, v in dataclasses.asdict(settings).items() if k != "name"},
        "settings": settings.name,
        "batches": len(groups), "cases": len(cases),
        "wall_time": total_time, "wall_time_units": "s",
        "harmonic_version": __version__,
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)
