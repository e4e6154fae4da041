"""Validation of :func:`harmonic.fit` and of the gloves: recovery, coverage, Dong's structure on ISO z, time domain.

- :func:`recovery`: the catalog models' own noise-free curves (ISO 10068: the
  driving-point impedance; Dong et al.: impedance and the transmissibilities of
  z1-z3 jointly, as Dong fitted them), every body parameter free, starts 40 % off
  (each parameter x 0.6 or x 1.4 at random): the largest relative error of a local
  fit from that start, of the default multi-start fit, and how often a plain
  ``scipy.optimize.least_squares`` (its defaults) from the same start gets there.
- :func:`coverage`: 3 % noise (log-normal on the modulus, normal on the phase in
  radians) on ISO z's impedance, refitted from the truth; the fraction of
  replicas whose reported 1-sigma interval holds the true value.
- :func:`dong_on_iso`: Dong's four-point structure fitted to ISO z's impedance
  from each of the published variants V1-V4.
- :func:`glove_time_domain`: the palm/handle transmissibility of a gloved model
  from :func:`validation.simulate` (DOP853 from rest, late window), by a
  least-squares sine fit of the two displacements.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
import xarray as xr

import harmonic
from harmonic.fit import FitWarning
from harmonic.fitkernel import model_curve
from harmonic.quantities import THIRD_OCTAVES

__all__ = ["recovery", "coverage", "dong_on_iso", "glove_time_domain", "catalog_curves", "noisy", "settle_time", "FREQUENCIES",
           "DONG"]

#: The fits' frequencies: one-third-octave centres 10-500 Hz [Hz] (ISO 10068's range).
FREQUENCIES = np.array(THIRD_OCTAVES)

#: Dong et al.'s published variants.
DONG = ("dong2007-v1", "dong2007-v2", "dong2007-v3", "dong2007-v4")


def _da(values, f, name=None):
    return xr.DataArray(values, coords={"frequency": f}, dims="frequency", name=name)


def catalog_curves(model, f=FREQUENCIES):
    """A model's own curves: the impedance, and for four points and more the transmissibilities of the others."""
    data = {"impedance": _da(model_curve(model, "impedance", f), f)}
    quantity = {"impedance": "impedance"}
    if model.n > 3:
        for j, pid in enumerate(model.point_ids):
            if j != model.drive_index:
                data[f"tr_{pid}"] = _da(model_curve(model, "transmissibility", f, point=j), f)
                quantity[f"tr_{pid}"] = f"transmissibility:{pid}"
    return xr.Dataset(data), quantity


def _body(model):
    return [k for k in model.parameters() if k != "tool_mass"]


def _quiet_fit(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitWarning)
        return harmonic.fit(*args, **kwargs)


def recovery(models=None, *, trials: int = 5, seed: int = 19) -> list[dict]:
    """Rows per model: free parameters, local fits reaching 1e-6, worst error local and multi-start, seconds."""
    rows = []
    for name in models or harmonic.names():
        truth = harmonic.load(name, tool_mass=0.0)
        data, quantity = catalog_curves(truth)
        free = _body(truth)
        values = truth.parameters()
        rng = np.random.default_rng(seed)
        local, multi, seconds, plain = [], [], [], []
        for _ in range(trials):
            start = truth.with_parameters(**{k: values[k] * s for k, s in
                                             zip(free, rng.choice([0.6, 1.4], size=len(free)))})
            err = lambda res: max(abs(res.parameters[k] / values[k] - 1) for k in free)   # noqa: E731
            local.append(err(_quiet_fit(start, data, free=free, quantity=quantity, starts=1)))
            plain.append(_scipy_local(start, data, free, quantity, values))
            t0 = time.perf_counter()
            res = _quiet_fit(start, data, free=free, quantity=quantity)
            seconds.append(time.perf_counter() - t0)
            multi.append(err(res))
        rows.append({"model": name, "free": len(free), "curves": len(data.data_vars),
                     "local_ok": int(np.sum(np.array(local) <= 1e-6)), "trials": trials,
                     "local_worst": float(np.max(local)), "multi_worst": float(np.max(multi)),
                     "scipy_ok": int(np.sum(np.array(plain) <= 1e-6)),
                     "seconds": float(np.median(seconds))})
    return rows


def _scipy_local(start, data, free, quantity, values) -> float:
    """A plain local least-squares (``scipy.optimize.least_squares``, its defaults: trf, finite differences) on
    the same residual, from the same start within the same bounds: the largest relative parameter error."""
    from scipy.optimize import least_squares

    from harmonic.fit import default_bounds
    from harmonic.fitdata import curves, targets
    from harmonic.fitkernel import Problem

    P = Problem(start, free, targets(start, curves(data, quantity), None))
    lo, hi = default_bounds(start, free)
    out = least_squares(lambda t: P.residual(t[None])[0], P.theta0, bounds=(np.log(lo), np.log(hi)))
    return float(max(abs(np.exp(x) / values[k] - 1) for x, k in zip(out.x, free)))


def noisy(values, level: float, rng):
    """``values * exp(level (n1 + i n2))``: log-normal modulus and normal phase [rad] noise of the same size."""
    return values * np.exp(level * rng.standard_normal(values.shape) + 1j * level * rng.standard_normal(values.shape))


def coverage(*, replicas: int = 200, level: float = 0.03, free=None, seed: int = 2026) -> dict:
    """Per free parameter of ISO z: the fraction of replicas with |fitted - true| <= stderr, and the median stderr."""
    truth = harmonic.load("iso10068-z", tool_mass=0.0)
    free = list(free or _body(truth))
    z = model_curve(truth, "impedance", FREQUENCIES)
    rng = np.random.default_rng(seed)
    inside, rel = [], []
    t0 = time.perf_counter()
    for _ in range(replicas):
        res = _quiet_fit(truth, _da(noisy(z, level, rng), FREQUENCIES), free=free, starts=1)
        inside.append([abs(res.parameters[k] - truth.parameters()[k]) <= res.stderr[k] for k in free])
        rel.append([res.stderr[k] / res.parameters[k] for k in free])
    inside = np.array(inside)
    return {"free": free, "replicas": replicas, "level": level, "inside": inside.mean(axis=0),
            "all": float(inside.mean()), "relative_stderr": np.median(rel, axis=0),
            "seconds": time.perf_counter() - t0}


def dong_on_iso(*, starts: int = 32) -> list[dict]:
    """Dong's structure (14 parameters) fitted to ISO z's impedance from V1-V4: fitted values, quality, warnings."""
    iso = harmonic.load("iso10068-z", tool_mass=0.0)
    data = _da(model_curve(iso, "impedance", FREQUENCIES), FREQUENCIES, "iso_z")
    out = []
    for name in DONG:
        start = harmonic.load(name, tool_mass=0.0)
        t0 = time.perf_counter()
        res = _quiet_fit(start, data, free=_body(start), starts=starts)
        db, deg = res.quality()["iso_z"]
        start_db = float(np.sqrt(np.mean((20 * np.log10(np.abs(model_curve(start, "impedance", FREQUENCIES) /
                                                                   data.values))) ** 2)))
        out.append({"start": name, "published": start.parameters(), "fitted": res.parameters, "rms_db": db,
                    "rms_deg": deg, "start_rms_db": start_db, "warnings": res.warnings, "model": res.model,
                    "seconds": time.perf_counter() - t0, "message": res.message})
    return out


def settle_time(model, *, decay: float = 30.0) -> float:
    """``decay / sigma`` [s], sigma the slowest decay rate of the free modes (eigenvalues of the state matrix)."""
    M, C, K = model.matrices()
    n = model.n
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return decay / float(np.min(-np.linalg.eigvals(A).real))


def glove_time_domain(gloved, frequency, *, force: float = 10.0, duration: float | None = None,
                      window: float = 0.25):
    """Palm/handle transmissibility from the time-domain module: (F,) complex, and the transient left (F,) at the
    start of the sine fit's window, ``exp(-sigma (duration - window))``.

    The last ``window`` seconds of a run of ``duration`` from rest (default: the
    settling time :func:`settle_time` plus the window), each
    displacement fitted by ``a sin(wt) + b cos(wt)`` (least squares), so
    ``Z = a + i b`` (``z = Im(Z e^{iwt})``) and ``TR = Z_palm / Z_handle``.
    """
    from validation import simulate

    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    if duration is None:                         # the free modes decayed by exp(-30) before the window
        duration = math.ceil(10.0 * (settle_time(gloved) + window)) / 10.0
    times = np.linspace(duration - window, duration, 2001)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # a short run's UnsettledWarning: the transient left is returned
        ds = simulate(gloved, f, duration, force=force, tool_mass=gloved.tool_mass, series=times)
    palm = gloved.point_ids.index(harmonic.glove.glove_of(gloved)[0].drive)
    z = ds.displacement_t.isel(variant=0)
    out = np.empty(f.size, dtype=complex)
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        basis = np.stack([np.sin(w * times), np.cos(w * times)], -1)
        amp = [complex(*np.linalg.lstsq(basis, z.isel(frequency=i, point=p).values, rcond=None)[0])
               for p in (palm, gloved.drive_index)]
        out[i] = amp[0] / amp[1]
    late = ds.late_start.isel(variant=0).values
    sigma = -np.log(ds.transient_left.isel(variant=0).values) / late      # slowest decay rate of the free modes
    return out, np.exp(-sigma * (duration - window))
