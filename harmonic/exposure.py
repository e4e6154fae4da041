"""Daily hand-arm vibration exposure from recordings (ISO 5349-1:2001, EU Directive 2002/44/EC).

Per task i (a recording and its daily duration T_i) and axis j:

- ``a_hw,j``: RMS of the Wh-weighted acceleration over the record (ISO 5349-1,
  eq. 1), by the digital filter of :mod:`harmonic.digital` (default) or, for a
  record of whole periods, exactly by FFT bins (``method="fft"``);
- the vibration total value ``a_hv = sqrt(sum_j a_hw,j^2)`` (eq. 3); a
  single-axis recording gives the a_hw of its axis (ISO 5349-1 then allows a
  factor 1.0-1.7 for the axes not measured: not applied);
- partial exposure ``A_i(8) = a_hv,i sqrt(T_i / T0)`` and the daily exposure
  ``A(8) = sqrt(sum_i a_hv,i^2 T_i / T0)``, ``T0 = 8 h`` (eq. 2 and 5);
- the EU Directive 2002/44/EC daily exposure action value 2.5 m/s^2 and limit
  value 5 m/s^2 (A(8)); a task alone reaches a value V after ``T0 (V / a_hv)^2``;
- exposure points ``100 (A(8) / 2.5)^2 = 2 a_hv^2 T[h]`` (a common practice; 100
  points = the action value, 400 = the limit value);
- ``D_y = 31.8 A(8)^-1.06`` years (ISO 5349-1, Annex C: exposure to 10 %
  prevalence of vibration-induced white finger; the annex's data cover A(8) of
  about 2-50 m/s^2);
- impulsiveness, weighted and unweighted, of the record less its mean: peak
  ``max |a - mean|``, crest factor peak / RMS, kurtosis ``m4 / m2^2`` (3 for a
  Gaussian signal), r.m.q. ``m4^(1/4)`` and its 8-hour value ``r.m.q. (T / T0)^(1/4)``
  (T the task's daily duration), from the central moments ``m2``, ``m4``
  accumulated piece by piece as power sums;
- the running a_hw (ISO 8041), one value per ``block`` (1 s): ``running="linear"``
  (default), the RMS of the weighted signal over each block (a last partial block
  is dropped); or ``running="exponential"``, the exponentially averaged running
  r.m.s. ``sqrt((1/tau) int_{-inf}^t a_w^2(s) e^{-(t-s)/tau} ds)`` with time
  constant ``tau = 1 s`` (from rest at the record's start), read at the end of
  each block (:class:`_Exponential` gives its discretisation);
- the one-third-octave spectrum per axis (:mod:`harmonic.spectrum`).

One pass over each recording (in pieces for a file-backed one): filter,
moments, blocks and Welch segments together.

Examples
--------
>>> import numpy as np
>>> from harmonic.recording import Recording
>>> t = np.arange(40_000) / 10_000.0
>>> r = Recording(np.stack([4.0 * np.sin(2 * np.pi * 16.0 * t), 0 * t, 0 * t]), 10_000.0)
>>> ds = exposure(r, durations=2.0, method="fft")
>>> round(ds.a_hw.sel(axis="x").item(), 4), round(float(ds.A8), 4), str(ds.attrs["verdict"])
(2.5229, 1.2614, 'below the action value')
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

import numpy as np

from ._version import __version__
from .errors import HarmonicError
from .recording import Recording, check_for_wh

__all__ = ["exposure", "parse_duration", "ACTION_VALUE", "LIMIT_VALUE", "T0_HOURS", "TAU", "RUNNING",
           "years_to_blanching", "time_to_reach", "verdict"]

#: EU Directive 2002/44/EC daily exposure action value, A(8) [m/s^2].
ACTION_VALUE = 2.5
#: EU Directive 2002/44/EC daily exposure limit value, A(8) [m/s^2].
LIMIT_VALUE = 5.0
#: Reference duration T0 [h].
T0_HOURS = 8.0
_UNIT_HOURS = {"h": 1.0, "hr": 1.0, "hour": 1.0, "hours": 1.0, "min": 1 / 60, "m": 1 / 60, "minutes": 1 / 60,
               "s": 1 / 3600, "sec": 1 / 3600, "seconds": 1 / 3600}


def parse_duration(value) -> float:
    """A daily duration in hours from a number [h] or text such as ``"2h"``, ``"30min"``, ``"45 s"``, ``"1h30min"``.

    Examples
    --------
    >>> parse_duration("1h30min"), parse_duration(2), parse_duration("90 s")
    (1.5, 2.0, 0.025)
    >>> parse_duration("2 weeks")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: duration must be hours or text like 2h, 30min, 45s, got '2 weeks'
    """
    if isinstance(value, (bool, np.bool_)):
        raise HarmonicError(f"duration must be a number of hours or text like 2h, got {value!r}")
    if isinstance(value, str):
        text = value.strip().lower().replace(" ", "")
        parts = re.findall(r"(\d+(?:\.\d*)?|\.\d+)([a-z]*)", text)
        if not parts or "".join(a + b for a, b in parts) != text or any(u and u not in _UNIT_HOURS for _, u in parts) \
                or (len(parts) > 1 and any(not u for _, u in parts)):
            raise HarmonicError(f"duration must be hours or text like 2h, 30min, 45s, got {value!r}")
        hours = sum(float(a) * _UNIT_HOURS.get(u, 1.0) for a, u in parts)
    else:
        try:
            hours = float(value)
        except (TypeError, ValueError):
            raise HarmonicError(f"duration must be a number of hours or text like 2h, got {value!r}") from None
    if not (math.isfinite(hours) and 0 <= hours <= 24):
        raise HarmonicError(f"duration must be from 0 to 24 h a day, got {value!r}")
    return hours


def years_to_blanching(a8):
    """``D_y = 31.8 A(8)^-1.06`` [years] (ISO 5349-1, Annex C); inf for A(8) = 0.

    Examples
    --------
    >>> round(float(years_to_blanching(2.5)), 2)
    12.03
    """
    a = np.asarray(a8, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(a > 0, 31.8 * np.power(np.where(a > 0, a, 1.0), -1.06), np.inf)


def time_to_reach(value: float, a_hv):
    """Daily time [h] after which a_hv reaches the A(8) ``value``: ``T0 (value / a_hv)^2`` (inf for a_hv = 0).

    Examples
    --------
    >>> float(time_to_reach(2.5, 5.0))
    2.0
    """
    a = np.asarray(a_hv, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(a > 0, T0_HOURS * (value / np.where(a > 0, a, 1.0)) ** 2, np.inf)


def verdict(a8: float) -> str:
    """``"below the action value"``, ``"at or above the action value"`` or ``"at or above the limit value"``.

    Examples
    --------
    >>> verdict(2.6)
    'at or above the action value'
    """
    return ("at or above the limit value" if a8 >= LIMIT_VALUE else
            "at or above the action value" if a8 >= ACTION_VALUE else "below the action value")


class _Moments:
    """Power sums per axis of pieces (axis, m): count, sum a, a^2, a^3, a^4, max, min."""

    def __init__(self):
        self.s = None

    def feed(self, x: np.ndarray) -> None:
        from .engine.whpass import power_sums

        self.add(power_sums(x))

    def add(self, sums: np.ndarray) -> None:
        """Add the power sums (axis, 7) of a piece (:func:`harmonic.engine.whpass.power_sums`)."""
        s = sums.T.copy()
        if self.s is None:
            self.s = s
        else:
            self.s[:5] += s[:5]
            self.s[5] = np.maximum(self.s[5], s[5])
            self.s[6] = np.minimum(self.s[6], s[6])

    def figures(self) -> dict:
        """rms, peak, crest, kurtosis, rmq (axis,) of the signal less its mean."""
        n, s1, s2, s3, s4, hi, lo = self.s
        mu = s1 / n
        m2 = np.maximum(s2 / n - mu * mu, 0.0)
        m4 = np.maximum(s4 / n - 4 * mu * s3 / n + 6 * mu * mu * s2 / n - 3 * mu**4, 0.0)
        rms = np.sqrt(m2)
        peak = np.maximum(hi - mu, mu - lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            return {"rms": rms, "peak": peak, "crest": peak / rms, "kurtosis": m4 / (m2 * m2), "rmq": m4 ** 0.25}


class _Blocks:
    """Mean squares of consecutive blocks of ``size`` samples (the running RMS), carried across pieces."""

    def __init__(self, size: int):
        self.size, self.out = size, []
        self.part, self.filled = None, 0               # sum of squares and count of the open block

    def feed(self, y: np.ndarray) -> None:
        if self.part is None:
            self.part = np.zeros(y.shape[0])
        i = 0
        if self.filled:                                # complete the open block
            i = min(self.size - self.filled, y.shape[1])
            self.part += np.einsum("ij,ij->i", y[:, :i], y[:, :i])
            self.filled += i
            if self.filled < self.size:
                return
            self.out.append((self.part / self.size)[:, None])
            self.part, self.filled = np.zeros(y.shape[0]), 0
        k = (y.shape[1] - i) // self.size
        if k:
            b = y[:, i:i + k * self.size].reshape(y.shape[0], k, self.size)
            self.out.append(np.einsum("ijk,ijk->ij", b, b) / self.size)
        rest = y[:, i + k * self.size:]
        if rest.shape[1]:
            self.part = np.einsum("ij,ij->i", rest, rest)
            self.filled = rest.shape[1]

    def result(self, axes: int) -> np.ndarray:
        return np.sqrt(np.concatenate(self.out, axis=1)) if self.out else np.zeros((axes, 0))


class _Exponential:
    """Exponential running mean square of pieces, read at the end of each block of ``size`` samples.

    ``d ms / dt = (a_w^2 - ms) / tau`` from ``ms = 0``, discretised step-invariantly
    (``a_w^2`` held over each sample interval ``T``, then the ODE solved exactly):
    ``ms_n = e^{-T/tau} ms_{n-1} + (1 - e^{-T/tau}) a_n^2``, the value at ``t = (n + 1) T``
    (:func:`scipy.signal.lfilter` of the squares, its state carried across pieces).
    A constant ``a^2 = A^2`` gives ``ms = A^2 (1 - e^{-t/tau})`` exactly at the samples.
    """

    def __init__(self, size: int, rate: float, tau: float):
        self.size, self.out, self.seen, self.zi = size, [], 0, None
        self.decay = math.exp(-1.0 / (rate * tau))

    def feed(self, y: np.ndarray) -> None:
        from scipy.signal import lfilter

        if self.zi is None:
            self.zi = np.zeros((y.shape[0], 1))
        ms, self.zi = lfilter([1.0 - self.decay], [1.0, -self.decay], y * y, axis=-1, zi=self.zi)
        ends = np.arange((-self.seen - 1) % self.size, y.shape[1], self.size)   # last samples of blocks
        if ends.size:
            self.out.append(ms[:, ends])
        self.seen += y.shape[1]

    def result(self, axes: int) -> np.ndarray:
        return np.sqrt(np.concatenate(self.out, axis=1)) if self.out else np.zeros((axes, 0))


#: Time constant of the exponential running a_hw [s] (ISO 8041).
TAU = 1.0
RUNNING = ("linear", "exponential")


def _assess(recording: Recording, method: str, block: float, spectra: bool, running: str = "linear") -> dict:
    """One pass: moments unweighted and weighted, the running a_hw, Welch (or exact FFT) band spectrum."""
    from .digital import fft_weighted, primed, wh_sos
    from .engine.whpass import filter_moments
    from .spectrum import Welch, fft_lines, segment_length

    check_for_wh(recording, length=recording.in_memory)     # a file's length: learnt by the pass, checked after
    mu, mw = _Moments(), _Moments()
    size = max(1, int(round(block * recording.rate)))
    run = _Blocks(size) if running == "linear" else _Exponential(size, recording.rate, TAU)
    out = {}
    if method == "fft":
        x = recording.values()
        y = fft_weighted(x, recording.rate)
        mu.feed(x)
        mw.feed(y)
        run.feed(y)
        if spectra:
            f, p = fft_lines(x, recording.rate)
            out["spectrum"] = (f, p, None)
    elif method == "filter":
        welch = Welch(recording.rate, segment_length(recording.rate, recording.shape[1])) if spectra else None
        sos, zi = np.array(wh_sos(recording.rate)), None
        for x in recording.pieces():
            if zi is None:                            # primed as weighted_pieces
                zi = primed(recording, sos)
            y, zi, sx, sy = filter_moments(sos, x, zi)
            mu.add(sx)
            mw.add(sy)
            run.feed(y)
            if welch is not None:
                welch.feed(x)
        if welch is not None:
            f, psd, K = welch.result()
            out["spectrum"] = (f, psd * (f[1] - f[0]), (psd, K))
    else:
        raise HarmonicError(f"method must be 'filter' or 'fft', got {method!r}")
    if not recording.in_memory:
        check_for_wh(recording)
    out.update(unweighted=mu.figures(), weighted=mw.figures(), running=run.result(len(recording.axes)),
               block=size / recording.rate)
    return out


def exposure(recordings, *, durations, method: str = "filter", spectra: bool = True, block: float = 1.0,
             running: str = "linear"):
    """Daily exposure of one or several tasks: a_hw per axis, a_hv, A(8), EU values, points, D_y, impulsiveness.

    Parameters
    ----------
    recordings : Recording or sequence of Recording
        One recording per task (its axes: any names; tasks may differ).
    durations : float, str or sequence of them, keyword-only
        Daily duration of each task: hours, or text like ``"2h"``, ``"30min"``.
    method : {"filter", "fft"}, keyword-only
        Wh weighting by the digital filter (any record, read in pieces) or exactly
        by FFT bins (a record of whole periods, in memory).
    spectra : bool, keyword-only
        Add the one-third-octave spectra (Welch for ``"filter"``, exact lines for ``"fft"``).
    block : float, keyword-only
        Block of the running a_hw [s]: its averaging time (linear) or reading interval (exponential).
    running : {"linear", "exponential"}, keyword-only
        The running a_hw (ISO 8041): the RMS over each block, or the exponential
        running r.m.s. with a 1-s time constant read at the end of each block
        (module docstring). ``attrs["running"]`` of the result says which.

    Returns
    -------
    xarray.Dataset
        dims ``task``, ``axis``, ``weighting`` (unweighted, Wh), ``block``,
        ``band``; see the module docstring for the variables. Global attrs:
        ``verdict``, ``action_value``, ``limit_value``, the discretisation.
    """
    import xarray as xr

    from .digital import DISCRETISATION
    from .spectrum import band_dataset

    recs = [recordings] if isinstance(recordings, Recording) else list(recordings) \
        if isinstance(recordings, Sequence) and not isinstance(recordings, str) else None
    if not recs or not all(isinstance(r, Recording) for r in recs):
        raise HarmonicError(f"recordings must be a Recording or a non-empty list of them, got "
                            f"{type(recordings).__name__}")
    durs = [durations] if isinstance(durations, (str, int, float, np.integer, np.floating)) else list(durations)
    if len(durs) != len(recs):
        raise HarmonicError(f"durations: give one per recording ({len(recs)}), got {len(durs)}")
    hours = np.array([parse_duration(d) for d in durs])
    if not (isinstance(block, (int, float)) and math.isfinite(block) and block > 0):
        raise HarmonicError(f"block must be > 0 s, got {block!r}")
    if running not in RUNNING:
        raise HarmonicError(f"running must be 'linear' or 'exponential', got {running!r}")
    axes = []
    for r in recs:
        axes += [a for a in r.axes if a not in axes]
    names = [r.name or f"task {i + 1}" for i, r in enumerate(recs)]
    if len(set(names)) < len(names):
        names = [f"{n} #{i + 1}" for i, n in enumerate(names)]
    I, J = len(recs), len(axes)
    fig = {k: np.full((I, J, 2), np.nan) for k in ("rms", "peak", "crest", "kurtosis", "rmq")}
    runs, spectra_ds = [], []
    for i, r in enumerate(recs):
        res = _assess(r, method, float(block), spectra, running)
        cols = [axes.index(a) for a in r.axes]
        for w, key in enumerate(("unweighted", "weighted")):
            for k in fig:
                fig[k][i, cols, w] = res[key][k]
        runs.append((cols, res["running"]))
        if spectra:
            f, p, welch = res["spectrum"]
            spectra_ds.append(band_dataset(r, f, p, welch, 0.95, "welch" if welch else "fft")
                              .drop_vars(["psd", "line_frequency"], errors="ignore").reindex(axis=axes))
    for k, v in fig.items():
        if not np.all(np.isfinite(v) | np.isnan(v)) and k not in ("crest", "kurtosis"):
            raise HarmonicError(f"exposure: {k} is not finite (a recording with infinite values?)")
    a_hw = fig["rms"][:, :, 1]
    a_hv = np.sqrt(np.nansum(a_hw**2, axis=1))
    partial = a_hv * np.sqrt(hours / T0_HOURS)
    A8 = float(np.sqrt(np.sum(a_hv**2 * hours) / T0_HOURS))
    points = 2.0 * a_hv**2 * hours
    nb = max(run.shape[1] for _, run in runs)
    run_values = np.full((I, J, nb), np.nan)
    for i, (cols, run) in enumerate(runs):
        run_values[i, cols, :run.shape[1]] = run
    rmq8 = fig["rmq"] * (hours[:, None, None] / T0_HOURS) ** 0.25
    TA, WA, W = ("task", "axis"), ("task", "axis", "weighting"), ("task",)
    data = {
        "a_hw": (TA, a_hw, {"long_name": "Wh-weighted RMS acceleration (ISO 5349-1)", "units": "m/s^2"}),
        "a_rms": (TA, fig["rms"][:, :, 0], {"long_name": "Unweighted RMS acceleration (record less its mean)",
                                             "units": "m/s^2"}),
        "a_hv": (W, a_hv, {"long_name": "Vibration total value sqrt(sum a_hw^2)", "units": "m/s^2"}),
        "duration": (W, hours, {"long_name": "Daily duration of the task", "units": "h"}),
        "record_duration": (W, np.array([r.duration for r in recs]), {"long_name": "Length of the recording",
                                                                       "units": "s"}),
        "partial_A8": (W, partial, {"long_name": "Partial daily exposure a_hv sqrt(T / 8 h)", "units": "m/s^2"}),
        "A8": ((), A8, {"long_name": "Daily exposure A(8) = sqrt(sum a_hv^2 T / 8 h)", "units": "m/s^2"}),
        "points": (W, points, {"long_name": "Exposure points 2 a_hv^2 T[h] (100 = action value)", "units": "1"}),
        "points_total": ((), float(points.sum()), {"long_name": "Exposure points of the day", "units": "1"}),
        "time_to_action": (W, time_to_reach(ACTION_VALUE, a_hv),
                           {"long_name": "Daily time for the task alone to reach the action value 2.5 m/s^2",
                            "units": "h"}),
        "time_to_limit": (W, time_to_reach(LIMIT_VALUE, a_hv),
                          {"long_name": "Daily time for the task alone to reach the limit value 5 m/s^2",
                           "units": "h"}),
        "years_to_blanching": ((), float(years_to_blanching(A8)),
                               {"long_name": "D_y = 31.8 A(8)^-1.06: years to 10 % prevalence of finger blanching "
                                             "(ISO 5349-1 Annex C)", "units": "year"}),
        "peak": (WA, fig["peak"], {"long_name": "Peak |a - mean|", "units": "m/s^2"}),
        "crest_factor": (WA, fig["crest"], {"long_name": "Crest factor peak / RMS", "units": "1"}),
        "kurtosis": (WA, fig["kurtosis"], {"long_name": "Kurtosis m4 / m2^2 (3: Gaussian)", "units": "1"}),
        "rmq": (WA, fig["rmq"], {"long_name": "Root mean quad (mean (a - mean)^4)^(1/4)", "units": "m/s^2"}),
        "rmq8": (WA, rmq8, {"long_name": "8-hour r.m.q. value rmq (T / 8 h)^(1/4)", "units": "m/s^2"}),
        "running_a_hw": (("task", "axis", "block"), run_values,
                         {"long_name": f"Running a_hw over {block:g}-s blocks" if running == "linear" else
                          f"Running a_hw, exponential ({TAU:g}-s time constant), at the end of each {block:g}-s block",
                          "units": "m/s^2", "averaging": running,
                          **({"time_constant": TAU, "time_constant_units": "s"} if running == "exponential" else {})}),
    }
    coords = {"task": ("task", names, {"long_name": "Task (recording)"}),
              "axis": ("axis", axes, {"long_name": "Axis"}),
              "weighting": ("weighting", ["unweighted", "Wh"], {"long_name": "Frequency weighting"}),
              "block": ("block", np.arange(nb) * float(block), {"long_name": "Start of the block", "units": "s"})}
    ds = xr.Dataset(data, coords=coords)
    if spectra:
        sp = xr.concat(spectra_ds, dim="task", data_vars="all", coords="minimal", compat="override",
                       join="outer").assign_coords(task=("task", names, {"long_name": "Task (recording)"}))
        keep = [v for v in ("band_rms", "band_rms_low", "band_rms_high") if v in sp]
        ds = ds.merge(sp[keep], compat="override")
        if "dof" in sp:
            ds["band_dof"] = sp["dof"] if "task" in sp["dof"].dims else sp["dof"].expand_dims(task=names)
            ds["band_dof"].attrs = {"long_name": "Equivalent degrees of freedom of the band estimate", "units": "1"}
    ds.attrs = {"title": "harmonic: daily hand-arm vibration exposure (ISO 5349-1, EU 2002/44/EC)",
                "verdict": verdict(A8), "action_value": ACTION_VALUE, "limit_value": LIMIT_VALUE,
                "values_units": "m/s^2", "T0_hours": T0_HOURS, "method": method,
                "weighting": DISCRETISATION if method == "filter" else "Wh by FFT bins (exact for whole periods)",
                "running": running, "kind": "exposure", "harmonic_version": __version__}
    return ds
