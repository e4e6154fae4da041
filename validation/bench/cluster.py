"""When does a dask cluster pay for a Monte Carlo study? In-process vs a 2-worker LocalCluster.

``python -m validation.bench.cluster [--samples N] [--frequencies F] [--repeats R]`` runs
:func:`harmonic.montecarlo.montecarlo_stats` (dong2007-v2, all body masses, k and c
log-normal with cv 0.15, steady state, F log-spaced frequencies 1-1000 Hz; the
quantiles, mean and std of the total and the segment shares) on the same draws:

- in-process, the default engine (the compiled kernel on the usable cores);
- in-process with ``HARMONIC_NUM_THREADS=1``;
- as dask tasks (one per frequency block) on a ``LocalCluster`` of 2 worker processes
  with 1 thread each (:data:`harmonic.parallel.WORKER_ENVIRON`), cluster start-up
  excluded, each worker reducing its blocks (only the statistics travel back);

and prints the median wall times, points/s, the ratios and the load average.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

__all__ = ["main"]


def _timed(fn, repeats):
    ts, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m validation.bench.cluster", description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=100_000)
    p.add_argument("--frequencies", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    from distributed import Client

    from harmonic.engine import compiled
    from harmonic.montecarlo import montecarlo_stats
    from harmonic.parallel import local_cluster

    compiled._kernel()
    f = np.geomspace(1.0, 1000.0, args.frequencies)
    points = args.samples * args.frequencies
    kw = dict(samples=args.samples, seed=1, reference=None)
    run = lambda **o: montecarlo_stats("dong2007-v2", f, **kw, **o)   # noqa: E731
    load0 = os.getloadavg()[0]
    rows = {}
    rows["in-process, default threads"], ref = _timed(run, args.repeats)
    os.environ["HARMONIC_NUM_THREADS"] = "1"
    rows["in-process, 1 thread"], _ = _timed(run, args.repeats)
    del os.environ["HARMONIC_NUM_THREADS"]
    with local_cluster(args.workers) as cluster, Client(cluster) as client:
        client.run(lambda: __import__("harmonic.engine.compiled", fromlist=["_kernel"])._kernel())
        run(parallel=True)                                            # warm the workers
        rows[f"LocalCluster, {args.workers} workers x 1 thread"], got = _timed(lambda: run(parallel=True),
                                                                             args.repeats)
    diff = max(float(np.nanmax(np.abs(got[k].values - ref[k].values) / np.abs(ref[k].values))) for k in ref.data_vars)
    base = rows["in-process, default threads"]
    print(f"dong2007-v2, {args.samples} samples x {args.frequencies} frequencies = {points:.3g} points; "
          f"median of {args.repeats}; load {load0:.2f} -> {os.getloadavg()[0]:.2f}")
    for name, t in rows.items():
        print(f"  {name:<38} {t:8.2f} s  {points / t:9.3g} points/s  {base / t:5.2f}x in-process")
    print(f"  largest relative difference cluster vs in-process: {diff:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
