"""Time stepping under arbitrary force histories: pulse trains, multi-harmonic and random forces.

The independent check of :func:`harmonic.respond`. Of harmonic it uses only the
model (:meth:`harmonic.Model.matrices`, the element dampings and incidence) and
the excitation's input data (the force coefficients ``F_k``, the band table);
the response, the powers, the absorbed power and the weighted acceleration all
come from scipy time stepping of

    M z'' + C z' + K z = F(t) e_d,        x_w' = A_w x_w + B_w z''_d,   a_w = C_w x_w

(the Wh filter of ISO 8041 in state-space form, from its own polynomial
coefficients by ``scipy.signal.tf2ss``), with quadrature states ``q' = p(t)^2``
for the paper's powers ``m_j z''_j z'_j``, ``C_jj z'_j^2``, ``K_jj z_j z'_j``
and ``q' = F z'_d``, ``q' = c_e (z'_a - z'_b)^2``, ``q' = z''_d^2``, ``q' = a_w^2``
for the input power, the absorbed power of each element and the two
accelerations. Over whole periods ``RMS = sqrt(q / T)`` and ``mean = q / T``.

Steady state, two ways (``steady=``):

- ``"settle"``: from rest, the solver runs whole periods until the free modes
  have decayed by ``exp(-SETTLE)`` (``t >= SETTLE / sigma``, sigma the slowest
  decay rate), then the quadratures are integrated over the next ``periods``
  whole periods (the paper's protocol, late whole periods);
- ``"shooting"`` (default, much faster for slowly decaying models): one period is
  stepped from rest, ``x(T) = Phi x(0) + b`` with ``x(0) = 0`` gives ``b``; the
  monodromy ``Phi = expm(A T)`` of the free system (scipy.linalg.expm) gives the
  periodic state ``x* = (I - Phi)^{-1} b``, and the quadratures are stepped over
  one period from ``x*``. Still time stepping of the force history; only the
  start is the periodic state instead of a long settling run.

Random excitation (:func:`simulate_random`): ``R`` records, each a Gaussian
realization ``F(t) = Im(sum_l c_l e^{i w_l t})`` with lines ``f_l = l / T_r`` on the
bands and complex Gaussian ``c_l`` with ``E|c_l|^2 = 2 S_l df`` (df = 1 / T_r, S_l
the band PSD times the part of the line's cell inside the band): a stationary
Gaussian process with the band spectrum, periodic in ``T_r``. Each record's steady
response is stepped as above over one ``T_r``; the estimates are means over the
records, with their standard error. Agreement is judged at 99 % confidence:
``|estimate - closed form| <= 2.576 SE`` (plus the lines' discretization of the
band integral, which ``df`` keeps far below the statistics).
"""

from __future__ import annotations

import math
import time

import numpy as np

from harmonic import HarmonicError
from harmonic.sweep import resolve_variants

__all__ = ["simulate_periodic", "simulate_random", "wh_state_space", "crosscheck_excitations", "render", "SETTLE",
           "Z99", "PULSES", "BANDS", "TOLERANCE"]

#: Decay exponent after which the late periods start (``exp(-30) = 9e-14``).
SETTLE = 30.0
#: Two-sided 99 % quantile of the standard normal.
Z99 = 2.5758293035489004


def wh_state_space():
    """``(A_w, B_w, C_w)`` of the ISO 8041 Wh filter from its polynomial coefficients (independent of harmonic.weighting).

    Examples
    --------
    >>> A, B, C = wh_state_space()
    >>> A.shape, B.shape, C.shape
    ((6, 6), (6, 1), (1, 6))
    """
    from scipy import signal

    w1, w2, w3, w4 = 2 * np.pi * 10**0.8, 2 * np.pi * 10**3.1, 100.0, 100.0
    q = 1 / np.sqrt(2)
    num = np.polymul(np.polymul([1.0, 0.0, 0.0], [w2**2]), np.array([1.0, w3]) * w4**2 / w3)
    den = np.polymul(np.polymul([1.0, w1 / q, w1**2], [1.0, w2 / q, w2**2]), [1.0, w4 / 0.64, w4**2])
    A, B, C, D = signal.tf2ss(num, den)
    assert np.all(D == 0)
    return A, B, C


class _System:
    """The augmented linear system ``y' = A y + b F(t)``, y = [z (n), v (n), x_w (6)], and its quadratures."""

    def __init__(self, model):
        M, C, K = model.matrices()
        self.m = np.diag(M).copy()
        self.C, self.K = C, K
        self.n = n = self.m.size
        self.d = d = model.drive_index
        self.B = model.incidence()
        self.c = model.dampings
        Aw, Bw, Cw = wh_state_space()
        self.Cw = Cw[0]
        s = 2 * n + 6
        A = np.zeros((s, s))
        A[:n, n:2 * n] = np.eye(n)
        A[n:2 * n, :n] = -K / self.m[:, None]
        A[n:2 * n, n:2 * n] = -C / self.m[:, None]
        A[2 * n:, 2 * n:] = Aw
        A[2 * n:, :2 * n] += Bw @ A[n + d:n + d + 1, :2 * n]        # filter input: z''_d
        b = np.zeros(s)
        b[n + d] = 1.0 / self.m[d]
        b[2 * n:] = Bw[:, 0] / self.m[d]
        self.A, self.b, self.s = A, b, s
        self.Q = 3 * n + 1 + self.c.size + 2                         # quadratures per record
        lam = np.linalg.eigvals(A[:2 * n, :2 * n])
        self.sigma = float(-lam.real.max())

    def rhs(self, force, R: int):
        """``y' `` of R records (each y (s + Q,)), force(t) -> (R,)."""
        n, s, d = self.n, self.s, self.d
        Cd, Kd = np.diag(self.C), np.diag(self.K)

        def f(t, y):
            y = y.reshape(R, s + self.Q)
            x = y[:, :s]
            F = force(t)                                             # (R,)
            dx = x @ self.A.T + F[:, None] * self.b
            z, v, a = x[:, :n], x[:, n:2 * n], dx[:, n:2 * n]
            dv = v @ self.B.T
            q = np.concatenate([(self.m * a * v) ** 2, (Cd * v * v) ** 2, (Kd * z * v) ** 2,
                                (F * v[:, d])[:, None], self.c * dv * dv, (a[:, d] ** 2)[:, None],
                                ((x[:, 2 * n:] @ self.Cw) ** 2)[:, None]], axis=1)
            return np.concatenate([dx, q], axis=1).ravel()

        return f

    def results(self, q: np.ndarray, T: float) -> dict:
        """Per-record results from the quadratures q (R, Q) over T."""
        n, e = self.n, self.c.size
        q = q / T
        return {"inertia": np.sqrt(q[:, :n]), "loss": np.sqrt(q[:, n:2 * n]), "elasticity": np.sqrt(q[:, 2 * n:3 * n]),
                "input_power": q[:, 3 * n], "absorbed": q[:, 3 * n + 1:3 * n + 1 + e],
                "a_rms": np.sqrt(q[:, -2]), "a_hw": np.sqrt(q[:, -1]), "mean_square": q}


def _step(system: _System, force, R: int, y0: np.ndarray, t0: float, t1: float, rtol: float, atol,
          *, scales: bool = False) -> tuple:
    from scipy.integrate import solve_ivp

    atol = np.tile(np.broadcast_to(atol, (system.s + system.Q,)), R)     # per state, the same for every record
    sol = solve_ivp(system.rhs(force, R), (t0, t1), y0.ravel(), method="DOP853", rtol=rtol, atol=atol)
    if sol.status != 0:
        raise RuntimeError(f"DOP853 failed: {sol.message}")
    y = sol.y[:, -1].reshape(R, -1)
    if scales:                                  # largest |state| over the steps, and the final quadratures
        return y, sol.nfev, np.abs(sol.y).max(axis=1).reshape(R, -1).max(axis=0)
    return y, sol.nfev


def _pieces(system, force, R, y0, t0, t1, rtol, atol, breaks, period):
    """:func:`_step` over [t0, t1] restarted at every ``p period + b``, ``b`` in ``breaks`` (kinks of the force)."""
    if not breaks:
        return _step(system, force, R, y0, t0, t1, rtol, atol)
    cuts = [p * period + b for p in range(int(t0 // period), int(math.ceil(t1 / period)) + 1) for b in breaks]
    edges = [t0, *sorted(c for c in cuts if t0 < c < t1), t1]
    y, nfev = y0, 0
    for a, b in zip(edges[:-1], edges[1:]):
        y, k = _step(system, force, R, y, a, b, rtol, atol)
        nfev += k
    return y, nfev


def _steady(system: _System, force, R: int, period: float, *, steady: str, periods: int, rtol: float,
            breaks=()) -> tuple:
    """Quadratures (R, Q) over ``periods`` whole periods of the steady state; (q, nfev, late start).

    The absolute tolerances come from a loose first period from rest (rtol 1e-5):
    ``1e-2 rtol`` times the largest value of each state (and of each quadrature)
    seen there. Nothing of harmonic's closed forms enters.
    """
    s, Q = system.s, system.Q
    y0 = np.zeros((R, s + Q))
    _, nfev, big = _step(system, force, R, y0, 0.0, period, 1e-5, np.full(s + Q, 1e-20), scales=True)
    atol = 1e-2 * rtol * np.maximum(big, 1e-300)
    if steady == "window":                                          # from rest over [0, periods * period]
        y, k = _pieces(system, force, R, y0, 0.0, periods * period, rtol, atol, breaks, period)
        return y[:, s:], nfev + k, 0.0
    if steady == "settle":
        start = math.ceil(SETTLE / system.sigma / period) * period
        y, k = _pieces(system, force, R, y0, 0.0, start, rtol, atol, breaks, period)
        nfev += k
    elif steady == "shooting":
        from scipy.linalg import expm

        y, k = _pieces(system, force, R, y0, 0.0, period, rtol, atol, breaks, period)   # from rest, one period
        nfev += k
        Phi = expm(system.A * period)
        y[:, :s] = np.linalg.solve(np.eye(s) - Phi, y[:, :s].T).T           # periodic state x*
        start = 0.0
    else:
        raise HarmonicError(f"steady must be 'settle' or 'shooting', got {steady!r}")
    y[:, s:] = 0.0
    y, k = _pieces(system, force, R, y, start, start + periods * period, rtol, atol, breaks, period)
    return y[:, s:], nfev + k, start


def simulate_periodic(variant, excitation, *, tool_mass: float = 6.0, steady: str = "shooting", periods: int = 1,
                      static: bool = False, rtol: float = 1e-11, window: float | None = None,
                      waveform: bool = False) -> dict:
    """Steady response to a periodic force (``Sine``, ``Periodic``, ``PulseTrain`` with ``quantity="force"``).

    ``window=T``: instead, the RMS and means over [0, T] of the response from rest
    (the Wh filter from rest too), for :func:`harmonic.respond` with ``window=T``.

    The force history is ``F(t) = sum_k Im(F_k e^{i k w0 t})`` from the excitation's
    coefficients (plus its mean if ``static``), stepped with DOP853; with ``waveform=True``
    (a :class:`~harmonic.excitation.PulseTrain`) the pulses themselves,
    ``PulseTrain.waveform(t)`` less the mean unless ``static``, stepped piece by piece
    (restarted at every pulse start, end and, for a triangle, its apex).

    Returns
    -------
    dict
        ``inertia``, ``loss``, ``elasticity`` (n,) [W], ``input_power`` [W],
        ``absorbed`` (e,) [W], ``a_rms``, ``a_hw`` [m/s^2], and ``nfev``,
        ``seconds``, ``late_start`` [s].

    Examples
    --------
    >>> from harmonic.excitation import PulseTrain
    >>> r = simulate_periodic("dong2007-v3", PulseTrain(500.0, 20.0, 5e-3, harmonics=8))
    >>> round(float(r["loss"].sum()), 4)
    3.8096
    """
    if getattr(excitation, "quantity", "force") != "force":
        raise HarmonicError("simulate_periodic steps force histories only (quantity='force')")
    model = resolve_variants(variant, tool_mass=tool_mass)[0]
    system = _System(model)
    k, F = excitation.coefficients()
    w = 2 * np.pi * float(excitation.fundamental) * k
    mean = float(excitation.mean) if static else 0.0

    def force(t):
        return np.array([mean + np.imag(np.exp(1j * w * t) @ F)])

    breaks = ()
    if waveform:
        shift = 0.0 if static else float(excitation.mean)
        width = float(excitation.width)
        breaks = (0.0, width / 2, width) if excitation.shape == "triangular" else (0.0, width)

        def force(t):  # noqa: F811
            return np.array([float(excitation.waveform(t)) - shift])

    start = time.perf_counter()
    P = 1.0 / float(excitation.fundamental)
    if window is not None:
        steady, periods = "window", window / P
    q, nfev, late = _steady(system, force, 1, P, steady=steady, periods=periods, rtol=rtol, breaks=breaks)
    out = {key: v[0] for key, v in system.results(q, periods * P).items()}
    out.update(nfev=nfev, seconds=time.perf_counter() - start, late_start=late)
    return out


def simulate_random(variant, excitation, *, records: int = 64, df: float = 0.5, tool_mass: float = 6.0,
                    seed: int = 2015, rtol: float = 1e-8) -> dict:
    """Estimates from ``records`` Gaussian realizations of a ``RandomBands`` force (see the module docstring).

    Returns
    -------
    dict
        For each quantity of :func:`simulate_periodic`: the estimate (mean over the
        records; the RMS powers as sqrt of the mean of the per-record mean squares)
        and ``"<name>_se"``, its standard error (delta method for the square roots);
        ``records``, ``df``, ``lines``, ``nfev``, ``seconds``.

    Examples
    --------
    >>> from harmonic.excitation import RandomBands
    >>> r = simulate_random("dong2007-v3", RandomBands([(20.0, 40.0, 4.0)]), records=4, df=2.0, rtol=1e-6)
    >>> r["lines"], bool(r["input_power_se"] < 0.2 * r["input_power"])
    (11, True)
    """
    if excitation.quantity != "force":
        raise HarmonicError("simulate_random steps force histories only (quantity='force')")
    model = resolve_variants(variant, tool_mass=tool_mass)[0]
    system = _System(model)
    table = excitation.table
    lo_l, hi_l = math.ceil(table[0, 0] / df - 0.5), math.floor(table[-1, 1] / df + 0.5)
    lines = np.arange(max(lo_l, 1), hi_l + 1)
    f = lines * df
    cell_lo, cell_hi = f - df / 2, f + df / 2
    power = np.zeros(f.size)                                         # S * (part of the cell in the bands)
    for lo, hi, S in table:
        power += S * np.clip(np.minimum(cell_hi, hi) - np.maximum(cell_lo, lo), 0.0, None)
    keep = power > 0
    f, power = f[keep], power[keep]
    rng = np.random.default_rng(seed)
    c = (rng.standard_normal((f.size, records)) + 1j * rng.standard_normal((f.size, records))) \
        * np.sqrt(power)[:, None]                                    # E|c|^2 = 2 S df: variance sum S df
    w = 2 * np.pi * f

    def force(t):
        return np.imag(np.exp(1j * w * t) @ c)

    start = time.perf_counter()
    q, nfev, _ = _steady(system, force, records, 1.0 / df, steady="shooting", periods=1, rtol=rtol)
    per = q * df                                                     # per-record mean squares / means (R, Q)
    mean = per.mean(axis=0)
    se = per.std(axis=0, ddof=1) / math.sqrt(records)
    n, e = system.n, system.c.size
    out = {}
    sl = {"inertia": slice(0, n), "loss": slice(n, 2 * n), "elasticity": slice(2 * n, 3 * n),
          "input_power": 3 * n, "absorbed": slice(3 * n + 1, 3 * n + 1 + e), "a_rms": -2, "a_hw": -1}
    for key, s in sl.items():
        root = key in ("inertia", "loss", "elasticity", "a_rms", "a_hw")
        est = np.sqrt(mean[s]) if root else mean[s]
        out[key] = est
        out[f"{key}_se"] = se[s] / (2 * np.sqrt(mean[s])) if root else se[s]
    out.update(records=records, df=df, lines=int(f.size), nfev=nfev, seconds=time.perf_counter() - start)
    return out


#: The pulse train and band spectrum of the cross-check.
PULSES = dict(peak=500.0, rate=30.0, width=4e-3, harmonics=20)
BANDS = ((10.0, 30.0, 4.0), (30.0, 60.0, 2.0), (60.0, 100.0, 0.5))
#: Tolerance of the deterministic cases (relative).
TOLERANCE = 1e-6


def _worst(num: dict, ds, keys) -> float:
    out = 0.0
    for k in keys:
        est = np.atleast_1d(num[k])
        ref = ds[k].values.ravel()[:est.size]
        out = max(out, float(np.max(np.abs(est / ref - 1.0))))
    return out


def crosscheck_excitations(*, quick: bool = False, progress=None) -> dict:
    """Time stepping against :func:`harmonic.respond`: pulse trains (deterministic) and random bands (statistical).

    - pulses (``PULSES``, half-sine; the pulses themselves are stepped, ``waveform=True``,
      as :func:`harmonic.respond` solves them exactly, no harmonics kept) on the paper's
      five models by shooting (quick: dong2007-v2), and from rest with late whole periods
      (``steady="settle"``) on dong2007-v3 (not in quick): max relative difference
      over every power, the input and absorbed power and a_rms, a_hw, against
      :data:`TOLERANCE`; and (not in quick) the window [0, 1 s] from rest on dong2007-v2;
    - random bands (``BANDS``): ``records`` Gaussian realizations (64 with df = 1 Hz;
      quick: 16 records of 0.2 s, df = 5 Hz, whose lines fall on the band edges) on
      dong2007-v3 and iso10068-z (quick: dong2007-v3): each quantity's difference
      against its 99 % half-width ``Z99 * SE``.

    The quick set crosses each path once (shooting under pulses, random records) in
    about 2 s of CPU; the Wh filter's 1.26 kHz pole makes DOP853 take about 10^4
    steps per simulated second whatever the tolerance.

    Returns a dict with ``rows`` (one per case), ``passed`` and ``seconds``.
    """
    import harmonic
    from harmonic.excitation import PulseTrain, RandomBands
    from harmonic.respond import respond          # to compare with, never to compute

    start = time.perf_counter()
    keys = ("inertia", "loss", "elasticity", "input_power", "absorbed", "a_rms", "a_hw")
    pulse = PulseTrain(**PULSES)
    rows = []
    models = ["dong2007-v2"] if quick else list(harmonic.PAPER)
    cases = [(m, "shooting") for m in models] + ([] if quick else [("dong2007-v3", "settle")])
    for name, steady in cases:
        if progress:
            progress(f"pulses on {name} ({steady})")
        ref = respond(name, pulse)
        num = simulate_periodic(name, pulse, steady=steady, rtol=1e-10 if steady == "shooting" else 1e-8,
                                waveform=True)
        worst = _worst(num, ref, keys)
        rows.append({"case": f"{pulse.label}, {name}", "method": f"DOP853, {steady}", "worst": worst,
                     "limit": TOLERANCE, "passed": worst <= TOLERANCE, "seconds": num["seconds"]})
    if not quick:                                   # the window from rest (harmonic.respond(window=T))
        if progress:
            progress("pulses on dong2007-v2, 1 s from rest")
        ref = respond("dong2007-v2", pulse, window=1.0)
        num = simulate_periodic("dong2007-v2", pulse, window=1.0, rtol=1e-10, waveform=True)
        worst = _worst(num, ref, keys)
        rows.append({"case": f"{pulse.label}, dong2007-v2", "method": "DOP853, window [0, 1 s] from rest",
                     "worst": worst, "limit": TOLERANCE, "passed": worst <= TOLERANCE, "seconds": num["seconds"]})
    bands = RandomBands(BANDS)
    records, df = (16, 5.0) if quick else (64, 1.0)
    for name in ["dong2007-v3"] + ([] if quick else ["iso10068-z"]):
        if progress:
            progress(f"random bands on {name} ({records} records)")
        ref = respond(name, bands)
        num = simulate_random(name, bands, records=records, df=df, rtol=1e-7)
        worst, ratio, width = 0.0, 0.0, 0.0
        for k in keys:
            est, se = np.atleast_1d(num[k]), np.atleast_1d(num[f"{k}_se"])
            r = ref[k].values.ravel()[:est.size]
            worst = max(worst, float(np.max(np.abs(est / r - 1))))
            ratio = max(ratio, float(np.max(np.abs(est - r) / (Z99 * se))))
            width = max(width, float(np.max(Z99 * se / r)))
        rows.append({"case": f"{bands.label}, {name}", "method": f"{records} records of {1.0 / df:g} s, "
                     f"{num['lines']} lines", "worst": worst, "limit": width, "passed": ratio <= 1.0,
                     "seconds": num["seconds"]})
    return {"rows": rows, "passed": all(r["passed"] for r in rows), "seconds": time.perf_counter() - start}


def render(check: dict) -> str:
    """The cross-check as a markdown section."""
    lines = ["## Excitations: time stepping vs harmonic.respond", "",
             "Pulse trains: max |relative difference| over all powers, input, absorbed, a_rms, a_hw (tolerance "
             f"{TOLERANCE:g}). Random bands: max |relative difference| against the largest 99 % half-width "
             f"({Z99:.3f} standard errors over the records; pass if every difference is inside its own).", "",
             "| case | method | max rel. difference | limit | pass | time [s] |", "|:---|:---|---:|---:|:---|---:|"]
    for r in check["rows"]:
        lines.append(f"| {r['case']} | {r['method']} | {r['worst']:.1e} | {r['limit']:.1e} | "
                     f"{'yes' if r['passed'] else 'NO'} | {r['seconds']:.1f} |")
    lines += ["", f"excitations: {'PASS' if check['passed'] else 'FAIL'} ({check['seconds']:.1f} s)"]
    return "\n".join(lines)
