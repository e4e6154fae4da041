"""Benchmark section: fitting ISO 10068 z's nine parameters to its 18 one-third-octave impedance points.

``run(quick=...)`` times, round-robin in one run, from the same starts (every
parameter 40 % off, x 0.6 or x 1.4 at random) on the same residual
(:class:`harmonic.fitkernel.Problem`: log-modulus and phase [rad] at 10-500 Hz,
``theta = ln p``, bounds the value / 10 and x 10):

- harmonic's local fit, one start: :func:`harmonic.fitkernel.levenberg_marquardt`
  with the analytic Jacobian (what :func:`harmonic.fit` runs per start);
- ``scipy.optimize.least_squares`` (method ``trf``, the same bounds and
  tolerances) with a finite-difference Jacobian (``jac="2-point"``): the baseline;
- the same with harmonic's analytic Jacobian (separates the Jacobian's share);
- 100 log-uniform starts within the bounds as one batch (the default multi-start
  search batched), and the same 100 one by one.

Each item reports the median wall time per start and the largest relative
parameter error reached (every start here reaches the truth).

``render(result)`` gives the markdown section.

Examples
--------
>>> r = run(quick=True, sizes=TINY)
>>> sorted(r["items"])[:2], r["starts"]
(['batch', 'harmonic'], 2)
>>> "least_squares" in render(r)
True
"""

from __future__ import annotations

import statistics
import time

import numpy as np

__all__ = ["run", "render", "problem", "SIZES", "TINY", "TITLE"]

TITLE = "Fitting"

#: Starts 40 % off, repeats, and the size of the multi-start batch, per run size.
SIZES = {"full": {"starts": 10, "repeats": 7, "batch": 100}, "quick": {"starts": 5, "repeats": 3, "batch": 100}}

#: For tests.
TINY = {"starts": 2, "repeats": 1, "batch": 4}


def problem():
    """ISO z (no tool mass), its nine body parameters free, its own impedance at the 18 one-third octaves."""
    import harmonic
    from harmonic.fitkernel import Problem, Target, model_curve
    from harmonic.quantities import THIRD_OCTAVES

    f = np.array(THIRD_OCTAVES)
    iso = harmonic.load("iso10068-z", tool_mass=0.0)
    free = [k for k in iso.parameters() if k != "tool_mass"]
    target = Target("impedance", None, f, model_curve(iso, "impedance", f), np.ones(f.size), np.ones(f.size))
    P = Problem(iso, free, [target])
    return P, P.theta0 - np.log(10.0), P.theta0 + np.log(10.0)


def run(*, quick: bool, sizes: dict | None = None) -> dict:
    """Time the items (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    from scipy.optimize import least_squares

    from harmonic.fit import MAX_ITERATIONS
    from harmonic.fitkernel import levenberg_marquardt

    from .tools import Timing, interleaved, load, repeats as repeat_count

    s = dict(sizes or SIZES["quick" if quick else "full"])
    reps = repeat_count(s["repeats"], quick=quick)
    P, lo, hi = problem()
    rng = np.random.default_rng(19)
    starts = P.theta0 + np.log(rng.choice([0.6, 1.4], size=(s["starts"], P.theta0.size)))
    batch = rng.uniform(lo, hi, size=(s["batch"], P.theta0.size))
    errors = {}

    def err(name, thetas):
        errors[name] = max(errors.get(name, 0.0), float(np.abs(np.exp(np.atleast_2d(thetas) - P.theta0) - 1).max()))

    def ours():
        for x in starts:
            err("harmonic", levenberg_marquardt(P.residual_jacobian, x[None], lo, hi, residual=P.residual,
                                                max_iter=MAX_ITERATIONS)[0])

    fun = lambda t: P.residual(t[None])[0]                         # noqa: E731 - the same residual for all
    jac = lambda t: P.residual_jacobian(t[None])[1][0]              # noqa: E731

    def scipy(kind):
        def go():
            for x in starts:                                            # the same bounds and tolerances
                out = least_squares(fun, x, jac=jac if kind == "analytic" else "2-point", bounds=(lo, hi),
                                    method="trf", xtol=1e-10, ftol=1e-14, gtol=1e-12, max_nfev=20000)
                err(f"scipy_{kind}", out.x)
        return go

    def batched():
        theta = levenberg_marquardt(P.residual_jacobian, batch, lo, hi, residual=P.residual,
                                    max_iter=MAX_ITERATIONS)[0]
        best = np.argmin(0.5 * np.sum(P.residual(theta) ** 2, axis=-1))
        err("batch", theta[best])

    def looped():
        for x in batch:
            levenberg_marquardt(P.residual_jacobian, x[None], lo, hi, residual=P.residual, max_iter=MAX_ITERATIONS)

    names = ["harmonic", "scipy_fd", "scipy_analytic", "batch", "looped"]
    timings = [Timing(n, "", 1) for n in names]
    loads = [load()]
    t0 = time.perf_counter()
    interleaved(timings, [ours, scipy("fd"), scipy("analytic"), batched, looped], reps)
    loads.append(load())
    per = {"harmonic": s["starts"], "scipy_fd": s["starts"], "scipy_analytic": s["starts"], "batch": 1, "looped": 1}
    items = {t.label: {"median": t.median / per[t.label], "min": min(t.wall) / per[t.label],
                       "error": errors.get(t.label, float("nan"))} for t in timings}
    return {"items": items, "starts": s["starts"], "batch": s["batch"], "repeats": reps, "load": loads,
            "seconds": time.perf_counter() - t0}


def render(result: dict) -> str:
    """The benchmark section as markdown (heading ``## Fitting``)."""
    r = result
    it = r["items"]
    base = it["scipy_fd"]["median"]

    def row(label, key, unit="per start", ref=None):
        x, ref_median = it[key], it[ref]["median"] if ref else base
        return (f"| {label} | {x['median'] * 1e3:.1f} ms {unit} | {x['min'] * 1e3:.1f} ms | "
                f"{ref_median / x['median']:.1f}x{' (vs one by one)' if ref else ''} | {x['error']:.1e} |")

    return "\n".join([
        f"## {TITLE}",
        "",
        f"ISO 10068 z, nine body parameters free, fitted to its own impedance at the 18 one-third octaves "
        f"10-500 Hz (log-modulus and phase residual, ln p within the value / 10 and x 10), from {r['starts']} "
        f"starts 40 % off; medians (and minima) over {r['repeats']} round-robin repeats, load {r['load'][0]:.2f} "
        f"to {r['load'][-1]:.2f}. Ratios: against `scipy.optimize.least_squares` (trf, the same bounds and "
        "tolerances) with a finite-difference Jacobian on the same residual, by median.",
        "",
        "| item | median | min | vs least_squares + finite differences | largest parameter error |",
        "|---|---:|---:|---:|---:|",
        row("harmonic, one start (Levenberg-Marquardt, analytic Jacobian)", "harmonic"),
        row("`least_squares`, finite-difference Jacobian", "scipy_fd"),
        row("`least_squares`, harmonic's analytic Jacobian", "scipy_analytic"),
        row(f"harmonic, {r['batch']} log-uniform starts in one batch", "batch", "in all", "looped"),
        row(f"harmonic, the same {r['batch']} starts one by one", "looped", "in all", "looped"),
        "",
    ])
