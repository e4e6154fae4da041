"""Benchmark section: design studies in memory, chunk by chunk and on a local cluster, per point vs the sweep.

Times, in one run (medians of the repeats, round-robin within each group):

- the baseline: ``harmonic.sweep`` of the study's model over many frequencies
  (points/s of the steady sweep, one variant);
- ``harmonic.study`` over a grid of tool masses and ``harmonic.montecarlo`` (all
  body masses, k and c log-normal, cv 0.15) in memory, one call each, the
  Monte Carlo reduced to its mean and standard deviation over the samples; the same
  two over other quantities (``quantity=["absorbed", "a_hw", "impedance"]`` on the grid,
  ``quantity="absorbed"`` under a prescribed acceleration in the Monte Carlo), the
  batched path of :mod:`harmonic.studyquantities`;
- the statistics of a Monte Carlo on many samples (10^8 points at full size) by
  :func:`harmonic.montecarlo.montecarlo_stats`, block by block so that the
  per-sample results are never held: in this process (default threads, and one
  thread), and with ``parallel=True`` on a ``distributed.LocalCluster`` of worker
  processes (:func:`harmonic.parallel.local_cluster`; its start-up is timed
  apart), each worker reducing its frequency blocks.

Every figure is a rate in points (sample x frequency) per second and its ratio
to the sweep's rate in the same run, by wall time and by CPU time of the process
(on a machine shared with other jobs the CPU ratio moves less: a 0.1 s sweep runs
between other jobs' bursts, a 20 s study does not). Section interface of
:mod:`validation.benchmark`: :func:`run` and :func:`render`.

Examples
--------
``run(quick=True, sizes=TINY)`` takes a few seconds (``tests/test_bench.py``); the
report from given times:

>>> from validation.bench.tools import Timing
>>> times = [("s0", Timing("sweep", "", 10**6, wall=[0.1])), ("s2", Timing("montecarlo", "", 10**6, wall=[0.4]))]
>>> print(render({"sizes": TINY, "load": [1.0, 1.0], "timings": times, "notes": []}).splitlines()[-2])
| s2 | montecarlo |  | 0.400 | 2.5e+06 | 0.25x | - |  |
"""

from __future__ import annotations

import os
import time

import numpy as np

from .tools import Timing, interleaved, load, repeats

__all__ = ["run", "render", "SIZES", "TINY", "TITLE"]

TITLE = "Design studies (in memory, block by block, cluster)"

#: Work of a full and of a quick run.
SIZES = {
    "full": {"variant": "dong2007-v2", "frequencies": 1000, "sweep": 200_000, "grid": 5000, "in_memory": 5000,
             "samples": 100_000, "chunk": 2500, "workers": 2, "repeats": 3},
    "quick": {"variant": "dong2007-v2", "frequencies": 100, "sweep": 20_000, "grid": 2000, "in_memory": 2000,
              "samples": 8000, "chunk": 2000, "workers": 2, "repeats": 2},
}

#: A few seconds' work with no cluster (for tests).
TINY = {"variant": "dong2007-v2", "frequencies": 20, "sweep": 2000, "grid": 50, "in_memory": 50,
        "samples": 200, "chunk": 100, "workers": 0, "repeats": 1}

SPREAD = 0.15
SEED = 1


def _reduce(ds, name: str = "total"):
    """The Monte Carlo's reduction: mean and standard deviation of a variable (the total power) over the samples."""
    return ds[name].mean("sample"), ds[name].std("sample")


def run(*, quick: bool, sizes: dict | None = None, log=print) -> dict:
    """Time the study items (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    import harmonic

    s = dict(sizes or SIZES["quick" if quick else "full"])
    F, variant, reps = s["frequencies"], s["variant"], repeats(s["repeats"], quick=quick)
    f = np.geomspace(1.0, 1000.0, F)
    fs = np.geomspace(1.0, 1000.0, s["sweep"])
    masses = np.linspace(1.0, 12.0, s["grid"])
    s["repeats"] = reps
    res = {"sizes": s, "load": [load()], "timings": [], "notes": []}
    log(f"  studies: {variant}, {F} frequencies, Monte Carlo of {s['samples']:,} samples", flush=True)

    def keep(key, t):
        res["timings"].append((key, t))
        log(f"  {key:>3} {t.label}: {t.median:,.3f} s", flush=True)
        return t

    def reduced(ds):
        return [a.values for a in _reduce(ds)]

    group = interleaved([
        Timing("baseline: `harmonic.sweep`, one variant", f"{s['sweep']:,} frequencies", s["sweep"],
               note="the steady sweep's rate, whole Dataset"),
        Timing("`harmonic.study`, tool mass grid, in memory", f"{s['grid']:,} tool masses x {F} f", s["grid"] * F,
               note="one call"),
        Timing("`harmonic.montecarlo` in memory + mean and std", f"{s['in_memory']:,} samples x {F} f",
               s["in_memory"] * F, note=f"all body parameters log-normal, cv {SPREAD}; one call"),
        Timing("`harmonic.study`, tool mass grid, absorbed, a_hw and impedance", f"{s['grid']:,} tool masses x {F} f",
               s["grid"] * F, note="`quantity=[...]`: the batched quantities path"),
        Timing("`harmonic.montecarlo`, absorbed power at 10 m/s^2 + mean and std", f"{s['in_memory']:,} samples x {F} f",
               s["in_memory"] * F, note="`quantity=\"absorbed\", acceleration=10`; mean and std per segment"),
    ], [lambda: harmonic.sweep(variant, fs),
        lambda: harmonic.study(variant, f, vary={"tool_mass": masses}),
        lambda: reduced(harmonic.montecarlo(variant, f, samples=s["in_memory"], spread=SPREAD, seed=SEED)),
        lambda: harmonic.study(variant, f, vary={"tool_mass": masses}, quantity=["absorbed", "a_hw", "impedance"]),
        lambda: [a.values for a in _reduce(harmonic.montecarlo(variant, f, samples=s["in_memory"], spread=SPREAD,
                                                               seed=SEED, quantity="absorbed", acceleration=10.0),
                                           "absorbed_segment")]], reps)
    for key, t in zip(("s0", "s1", "s2", "s1q", "s2q"), group):
        keep(key, t)
    from harmonic.montecarlo import montecarlo_stats

    work, points = f"{s['samples']:,} samples x {F} f", s["samples"] * F
    kw = dict(samples=s["samples"], spread=SPREAD, seed=SEED, reference=None)
    stats = lambda **o: montecarlo_stats(variant, f, **kw, **o)   # noqa: E731
    one_thread = _with_env("HARMONIC_NUM_THREADS", "1", stats)
    items = [Timing("`harmonic.montecarlo_stats` in process (block by block), default threads", work, points,
                    note="quantiles, mean and std of total and shares; one frequency block in memory"),
             Timing("`harmonic.montecarlo_stats` in process, one thread", work, points,
                    note="`HARMONIC_NUM_THREADS=1`")]
    fns = [stats, one_thread]
    try:
        import dask  # noqa: F401
        from distributed import Client
    except ImportError:
        res["notes"].append("dask not installed: the cluster item was not run")
        s["workers"] = 0
    if not s["workers"]:
        res["notes"].append("no cluster in this run (workers = 0)")
        for key, t in zip(("s3", "s4"), interleaved(items, fns, reps)):
            keep(key, t)
        res["load"].append(load())
        return res
    from harmonic.parallel import local_cluster

    t0 = time.perf_counter()
    with local_cluster(s["workers"]) as cluster, Client(cluster) as client:
        client.submit(sum, [1]).result()
        res["cluster_start_s"] = time.perf_counter() - t0
        stats(parallel=True)                                    # warm the workers (imports, kernel load)
        items.append(Timing(f"LocalCluster, {s['workers']} worker processes, `parallel=True`", work, points,
                            note="1 thread each; every worker reduces its frequency blocks; start-up not included"))
        got = []
        fns.append(lambda: got.append(stats(parallel=True)))
        for key, t in zip(("s3", "s4", "s5"), interleaved(items, fns, reps)):
            keep(key, t)
    ref = stats()
    res["cluster_max_rel_diff"] = float(max(np.nanmax(np.abs(got[-1][k].values - ref[k].values) /
                                                      np.abs(ref[k].values)) for k in ref.data_vars))
    res["load"].append(load())
    return res


def _with_env(name: str, value: str, fn):
    """``fn`` run with the environment variable ``name`` set to ``value`` (restored after)."""
    def run():
        old = os.environ.get(name)
        os.environ[name] = value
        try:
            return fn()
        finally:
            if old is None:
                del os.environ[name]
            else:
                os.environ[name] = old
    return run


def render(result: dict) -> str:
    """The section's Markdown (heading ``## Design studies ...``)."""
    s, rows = result["sizes"], dict(result["timings"])
    base = rows["s0"].rate
    lines = [
        f"## {TITLE}",
        "",
        f"`{s['variant']}`, {s['frequencies']} log-spaced frequencies 1 Hz-1 kHz; a point is one (sample or grid "
        "value, frequency): one complex solve and the 12 RMS powers. The Monte Carlo varies all body masses, k and c "
        f"(log-normal, cv {SPREAD}, seed {SEED}) and is reduced to the mean and standard deviation of the total "
        f"power over the samples. Median of {s['repeats']} repeats, round-robin within the in-memory items and "
        f"within the dask items; load (1 min) {result['load'][0]:.2f} at start, {result['load'][-1]:.2f} at end. "
        "Ratio: points/s of the item / points/s of the sweep (item s0), in this run.",
        "",
        "| # | item | work | median wall [s] | points/s | per point vs the sweep | same, CPU time | note |",
        "|---|---|---|---:|---:|---:|---:|---|",
    ]
    cpu0 = rows["s0"].points / rows["s0"].cpu_median if rows["s0"].cpu else float("nan")
    for key, t in result["timings"]:
        cpu = f"{t.points / t.cpu_median / cpu0:.2f}x" if t.cpu and cpu0 == cpu0 else "-"
        lines.append(f"| {key} | {t.label} | {t.work} | {t.median:,.3f} | {t.rate:,.3g} | {t.rate / base:.2f}x | "
                     f"{cpu} | {t.note} |")
    lines.append("")
    if "s5" in rows:
        lines.append(f"- Cluster vs in process: **{rows['s3'].median / rows['s5'].median:.2f}x** the default "
                     f"threads, **{rows['s4'].median / rows['s5'].median:.2f}x** one thread; "
                     f"cluster start-up {result['cluster_start_s']:.1f} s (not included); the cluster's statistics "
                     f"equal the in-process ones to {result['cluster_max_rel_diff']:.1e} (max relative difference).")
    lines += [f"- {note}" for note in result["notes"]]
    return "\n".join(lines) + "\n"
