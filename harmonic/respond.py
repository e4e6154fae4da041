"""Steady response to any excitation (sine, periodic, pulse train, random bands): powers, absorbed, a_hw.

:func:`respond` returns the paper's RMS powers (inertia, loss, elasticity per
point, their total and shares, eq. 4.2-4.9) under an excitation of
:mod:`harmonic.excitation`, with the time-mean input power, the power absorbed
by each element's damper and by each body segment, and the unweighted and
ISO 5349-1 Wh-weighted RMS acceleration of the drive point (:doc:`/guide/biodynamics`,
:doc:`/guide/weighting`).
All in closed form; no time stepping.

Periodic excitations (``Sine``, ``Periodic``, ``PulseTrain``), force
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

H (the number of harmonics) is the only truncation. The mean ``F_mean`` is the
static feed force: by default it is excluded from the vibration (it moves
nothing periodic) and reported in the coordinate ``static_force``; with
``static=True`` the static deflection ``z0 = K^{-1} e_d F_mean`` is added to the
displacement, which changes the elasticity term ``K_jj z_j z'_j`` only.

Prescribed acceleration (``quantity="acceleration"``): for a :class:`Sine`, the
force amplitude ``A / |w^2 H_dd|`` (:doc:`/guide/excitations`); for a periodic waveform,
each harmonic's complex force ``F_k = -A_k / (w_k^2 H_dd(w_k))``, so that the
drive-point acceleration harmonic is exactly ``A_k`` (for one harmonic the two
differ by a phase only, and every power is the same).

Random excitation (:class:`RandomBands`), stationary zero-mean Gaussian with the
one-sided force PSD ``S`` (for an acceleration, ``S / |w^2 H_dd|^2``):
``E[x y] = int S Re(H_x conj(H_y)) df`` per band, to <= 1e-9 relative with an
error estimate (:func:`harmonic.engine.spectral.band_integrals`, cut at the
modes and, for an acceleration, at the zeros of ``H_dd``), and the Gaussian
moment identities of :func:`harmonic.engine.products.gaussian_powers`. The
means (input, absorbed) equal those of a sine of the same variance; the RMS of a
power product is sqrt(2) times the sine's.

The finite window from rest (``window=T``, periodic forces): the response from
rest is the periodic response plus the free decay that cancels it at t = 0, a
finite sum of exponentials; every integrand over [0, T] is then integrated to
rounding period by period (:mod:`harmonic.engine.forcedwindow`), the Wh filter
started at rest too; with ``static=True`` the mean force is applied from t = 0.
Not offered for a random excitation (a response started from rest is not
stationary: the steady statistics are the ones offered) nor for a prescribed
acceleration (from rest, the steady-state force does not give the prescribed
motion).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import xarray as xr

from ._version import __version__
from .assemble import diagonals
from .errors import HarmonicError
from .excitation import UNITS, PulseTrain, RandomBands, Sine, expand
from .model import SEGMENTS, Model
from .quantities import absorbed_power, element_segments, unit_response
from .engine.spectral import band_integrals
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


def _modes(m, C, K, drive: int, *, clamped: bool) -> np.ndarray:
    """Breakpoints [Hz]: damped natural frequencies and half-power points (and of the clamped system)."""
    out = []
    systems = [(m, C, K)]
    if clamped and m.size > 1:
        keep = [i for i in range(m.size) if i != drive]
        systems.append((m[keep], C[np.ix_(keep, keep)], K[np.ix_(keep, keep)]))
    for mm, CC, KK in systems:
        n = mm.size
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -KK / mm[:, None]
        A[n:, n:] = -CC / mm[:, None]
        lam = np.linalg.eigvals(A)
        fr, bw = np.abs(lam.imag) / (2 * np.pi), np.abs(lam.real) / (2 * np.pi)
        for s in (0.0, 1.0, -1.0, 3.0, -3.0):
            out.append(fr + s * bw)
    bp = np.concatenate(out)
    return bp[bp > 0]


def _periodic(model: Model, exc, static: bool) -> dict:
    m, C, K = model_arrays(model)
    Cd, Kd = diagonals(C, K)
    d = model.drive_index
    k, F = exc.coefficients()
    f0 = float(exc.fundamental)
    w0 = 2.0 * np.pi * f0
    wk = w0 * k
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
            "line_input": line_input, "error": float("nan")}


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
    I, err = band_integrals(integrand, t[:, :2], breakpoints=_modes(m, C, K, d, clamped=acc))
    S = t[:, 2:3]
    mom = (I * S).sum(axis=0)
    e_abs = (err * S).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.where(mom > 0, e_abs / mom, 0.0)
    Ezz, Evv, Eaa = mom[:n], mom[n:2 * n], mom[2 * n:3 * n]
    p = gaussian_powers(Ezz, Evv, Eaa, m, Cd, Kd)
    ne = c.size
    return {**p, "input_power": float(mom[3 * n]), "absorbed": mom[3 * n + 1:3 * n + 1 + ne],
            "a_rms": math.sqrt(float(Eaa[d])), "a_hw": math.sqrt(float(mom[3 * n + 1 + ne])),
            "force_rms": math.sqrt(float(mom[-1])), "line_input": I[:, 3 * n] * t[:, 2],
            "error": float(rel.max())}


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


def _augmented(model: Model):
    """``(A, b, parts)``: first-order system x = [z, v, x_w] with the Wh filter on the drive acceleration."""
    from .weighting import wh_state_space

    m, C, K = model_arrays(model)
    n, d = model.n, model.drive_index
    Aw, Bw, Cw = wh_state_space()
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


def _periodic_window(model: Model, exc, static: bool, T: float) -> dict:
    """Window [0, T] from rest (:func:`harmonic.engine.forcedwindow.window_integrals`)."""
    from .engine.forcedwindow import window_integrals

    A, b, (m, C, K, Cw) = _augmented(model)
    Cd, Kd = diagonals(C, K)
    n, d = model.n, model.drive_index
    B, c = model.incidence(), model.dampings
    k, F = exc.coefficients()

    def integrand(x, f):
        z, v = x[:, :n], x[:, n:2 * n]
        a = (x @ A[n:2 * n].T) + f[:, None] * b[n:2 * n]
        dv = v @ B.T
        return np.concatenate([(m * a * v) ** 2, (Cd * v * v) ** 2, (Kd * z * v) ** 2, (f * v[:, d])[:, None],
                               c * dv * dv, (a[:, d] ** 2)[:, None], ((x[:, 2 * n:] @ Cw) ** 2)[:, None],
                               (f * f)[:, None]], axis=1)

    I = window_integrals(A, b, integrand, 2.0 * np.pi * float(exc.fundamental), k, F,
                         float(exc.mean) if static else 0.0, T) / T
    e = c.size
    return {"inertia": np.sqrt(I[:n]), "loss": np.sqrt(I[n:2 * n]), "elasticity": np.sqrt(I[2 * n:3 * n]),
            "input_power": float(I[3 * n]), "absorbed": I[3 * n + 1:3 * n + 1 + e], "a_rms": math.sqrt(I[-3]),
            "a_hw": math.sqrt(I[-2]), "force_rms": math.sqrt(I[-1]), "line_input": np.full(k.size, np.nan),
            "error": float("nan")}


def respond(variants, excitation, *, tool_mass: float | None = None, window: float | None = None,
            static: bool = False) -> xr.Dataset:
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
    for i, model in enumerate(models):
        seg = element_segments(model)
        seg_of.append(seg)
        for j, exc in enumerate(items):
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                r = _random(model, exc) if isinstance(exc, RandomBands) else \
                    _periodic(model, exc, static) if window is None else _periodic_window(model, exc, static, window)
                total_and_share(r)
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
                                    "(an undamped resonance, or a frequency too high for double precision)")
    return _dataset(models, items, param, values, lines, L, power, scalars, absorbed, by_segment, line_input,
                    seg_of, tool_mass, static, window)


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
    data["force_rms"] = (S, scalars["force_rms"], {"long_name": "RMS of the dynamic force on the drive point",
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
                      {"long_name": "Harmonics kept, H (the only truncation; 0: random)"}),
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
                                       "excitation, exact in H harmonics) or stationary statistics (random)")}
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
