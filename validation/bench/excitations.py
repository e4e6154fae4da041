"""Benchmark section: :func:`harmonic.respond` under an exact pulse train and a 3-band random spectrum.

``run(quick=...)`` times, in one run (medians of interleaved repeats, the machine load recorded):

- ``respond("all", PulseTrain(500 N, 30 Hz, 4 ms))`` on the five paper models (one call, one batch),
  on :data:`VARIANTS_PER_MODEL` tool masses of each (40 models in one call) and
  ``respond("dong2007-v2", ...)`` (one model), exact, against the same
  train as a harmonic sum of H = 100 (``PulseTrain(..., harmonics=100).to_periodic()``: the method
  before exact pulses, truncated; interleaved repeats), against the plain sine sweep of the same 100 frequencies
  (``harmonic.sweep``) and, not in quick mode, against time stepping one model's pulses to the
  steady state (``validation.forced``, shooting, DOP853 rtol 1e-9);
- ``respond("all", RandomBands(3 bands))``, against ``scipy.integrate.quad_vec``
  on the same integrands (epsrel 1e-10, the modes as breakpoints), the
  straightforward adaptive route.

``render(result)`` gives the markdown section.

Measured on 2 shared cores (ratio = H = 100 baseline time / exact time, medians of interleaved repeats in one
run). Before the exact path was batched and run with one BLAS thread, the same script on the previous code at
load 8.5: 0.37x (5 paper models), 0.68x (one model), 0.17x (40 models; 1107 ms against 193 ms); this
section on it at load 7.8: 0.4x and 0.8x. After, at load 7.6 to 9: 0.91-1.12x (5 models), 0.6-0.92x
(one model: the fixed cost of a call dominates) and 1.03-1.25x (40 models; 136 ms against 144 ms at load
8.5), time stepping one model 110x slower than the exact path.

Examples
--------
>>> r = {"items": {"pulses": 0.02, "pulses-h100-baseline": 0.02, "pulses-one": 0.004,
...                "pulses-one-h100-baseline": 0.004, "pulses-batch": 0.1, "pulses-batch-h100-baseline": 0.12,
...                "pulses-sweep-baseline": 0.01, "random": 0.04,
...                "random-quad_vec-baseline": 0.6}, "repeats": 3, "load": 1.0, "integration_error": 1e-15}
>>> print(render(r).splitlines()[-1])
|   baseline: scipy.integrate.quad_vec, epsrel 1e-10, same integrands | 600.0 | 15.00x |
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

__all__ = ["run", "render", "PULSES", "BANDS", "SIZES", "TINY", "TITLE", "BASELINE_HARMONICS", "VARIANTS_PER_MODEL",
           "variants"]

TITLE = "Excitations: respond under pulse trains and random bands"

#: Repeats, tool masses per paper model of the batched item and whether the time-stepping baseline runs
#: (about 10 s), per run size.
SIZES = {"full": {"repeats": 7, "variants": 8, "time_domain": True},
         "quick": {"repeats": 3, "variants": 2, "time_domain": False}}

#: For tests: one repeat, no time stepping.
TINY = {"repeats": 1, "variants": 2, "time_domain": False}

PULSES = dict(peak=500.0, rate=30.0, width=4e-3)
#: Harmonics of the truncated baseline (the method before exact pulse trains).
BASELINE_HARMONICS = 100
BANDS = ((10.0, 100.0, 4.0), (100.0, 300.0, 1.0), (300.0, 1000.0, 0.1))
#: Tool masses per paper model of the batched item in a full run (0.5 to 8 kg).
VARIANTS_PER_MODEL = SIZES["full"]["variants"]


def variants(count: int = VARIANTS_PER_MODEL) -> list:
    """The five paper models at ``count`` tool masses each (0.5 to 8 kg), named apart."""
    import dataclasses

    import harmonic

    return [dataclasses.replace(m, tool_mass=float(t), id=f"{m.id}-{i}", name=f"{m.name}-{i}")
            for i, t in enumerate(np.linspace(0.5, 8.0, count)) for m in map(harmonic.load, harmonic.PAPER)]


def _median(fn, repeats: int) -> float:
    fn()                                           # warm-up (imports, caches)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _interleaved(fns: dict, repeats: int) -> dict:
    """Medians of ``repeats`` rounds, each calling every function once in turn (after one warm-up round)."""
    for fn in fns.values():
        fn()
    times = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    return {k: statistics.median(v) for k, v in times.items()}


def _quad_vec_random():
    """The random moments of the five models by scipy.integrate.quad_vec (the baseline)."""
    from scipy.integrate import quad_vec

    import harmonic
    from harmonic.quantities import unit_response
    from harmonic.respond import _modes
    from harmonic.sweep import model_arrays

    out = []
    for name in harmonic.PAPER:
        model = harmonic.load(name)
        m, C, K = model_arrays(model)
        d = model.drive_index
        bp = _modes(m, C, K, d, clamped=False)

        def g(f):
            w = 2 * np.pi * f
            H = unit_response(m, C, K, np.array([w]), d)[0]
            h2 = np.abs(H) ** 2
            return np.concatenate([h2, w**2 * h2, w**4 * h2])

        total = 0.0
        for lo, hi, S in BANDS:
            pts = [x for x in bp if lo < x < hi]
            total = total + S * quad_vec(g, lo, hi, epsrel=1e-10, points=pts or None)[0]
        out.append(total)
    return out


def run(*, quick: bool, sizes: dict | None = None) -> dict:
    """Time the items (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    import harmonic
    from harmonic.excitation import PulseTrain, RandomBands
    from harmonic.respond import respond

    from .tools import repeats as repeat_count

    s = dict(sizes or SIZES["quick" if quick else "full"])
    repeats = repeat_count(s["repeats"], quick=quick)
    pulse = PulseTrain(**PULSES)
    truncated = PulseTrain(**PULSES, harmonics=BASELINE_HARMONICS).to_periodic()
    bands = RandomBands(BANDS)
    freqs = PULSES["rate"] * np.arange(1, BASELINE_HARMONICS + 1)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    many = variants(s.get("variants", VARIANTS_PER_MODEL))
    items = _interleaved({"pulses": lambda: respond("all", pulse),
                          "pulses-h100-baseline": lambda: respond("all", truncated),
                          "pulses-one": lambda: respond("dong2007-v2", pulse),
                          "pulses-one-h100-baseline": lambda: respond("dong2007-v2", truncated),
                          "pulses-batch": lambda: respond(many, pulse),
                          "pulses-batch-h100-baseline": lambda: respond(many, truncated)}, repeats)
    items.update({
        "pulses-sweep-baseline": _median(lambda: harmonic.sweep("all", freqs), repeats),
        "random": _median(lambda: respond("all", bands), repeats),
        "random-quad_vec-baseline": _median(_quad_vec_random, max(1, repeats // 2)),
    })
    if s["time_domain"]:
        from ..forced import simulate_periodic

        t = time.perf_counter()
        simulate_periodic("dong2007-v2", pulse, rtol=1e-9, waveform=True)
        items["pulses-timestep-baseline-one-model"] = time.perf_counter() - t
    check = respond("all", bands)
    return {"items": items, "repeats": repeats, "load": load, "quick": quick, "variants": len(many),
            "integration_error": float(check.integration_error.max())}


def render(result: dict) -> str:
    """The benchmark section as markdown."""
    it = result["items"]
    rows = [("respond, exact half-sine pulse train, 5 paper models (one call)", it["pulses"], None),
            (f"  baseline: the same train as {BASELINE_HARMONICS} harmonics (truncated, the previous method)",
             it["pulses-h100-baseline"], it["pulses-h100-baseline"] / it["pulses"]),
            ("  baseline: harmonic.sweep of a sine at the same 100 frequencies", it["pulses-sweep-baseline"],
             it["pulses-sweep-baseline"] / it["pulses"]),
            ("respond, exact half-sine pulse train, one model (dong2007-v2)", it["pulses-one"], None),
            (f"  baseline: the same train as {BASELINE_HARMONICS} harmonics", it["pulses-one-h100-baseline"],
             it["pulses-one-h100-baseline"] / it["pulses-one"])]
    if "pulses-timestep-baseline-one-model" in it:
        b = it["pulses-timestep-baseline-one-model"]
        rows.append(("  baseline: time stepping the pulses to the steady state (validation.forced, shooting)", b,
                     b / it["pulses-one"]))
    if "pulses-batch" in it:
        count = result.get("variants", 5 * VARIANTS_PER_MODEL)
        rows += [(f"respond, exact half-sine pulse train, {count} models (5 paper models x "
                  f"{count // 5} tool masses, one call)", it["pulses-batch"], None),
                 (f"  baseline: the same train as {BASELINE_HARMONICS} harmonics", it["pulses-batch-h100-baseline"],
                  it["pulses-batch-h100-baseline"] / it["pulses-batch"])]
    rows += [("respond, 3-band random force (10-1000 Hz), 5 paper models", it["random"], None),
             ("  baseline: scipy.integrate.quad_vec, epsrel 1e-10, same integrands", it["random-quad_vec-baseline"],
              it["random-quad_vec-baseline"] / it["random"])]
    lines = [f"## {TITLE}", "",
             f"Medians of {result['repeats']} repeats in one run (load average {result['load']:.2f}); the ratio "
             "is baseline time / respond time (above 1: respond is faster). Random: largest "
             f"estimated relative error of the spectral integrals {result['integration_error']:.1e}.", "",
             "| item | time [ms] | ratio |", "|:---|---:|---:|"]
    for name, t, ratio in rows:
        lines.append(f"| {name} | {1e3 * t:.1f} | {'' if ratio is None else f'{ratio:.2f}x'} |")
    return "\n".join(lines)
