"""Benchmark section: peak memory of a large steady sweep (5 variants x 10^6 frequencies), in child processes,
and its time against writing the same bytes into fresh memory.

Each measurement runs in a fresh child: ``traced`` is tracemalloc's peak of the
Python/numpy allocations, ``kept`` what the result holds at the end, ``max RSS``
the process high-water mark (interpreter and imports included; ``RSS before``
the mark after the imports and a small warm-up sweep). The ratio is the peak
to what the result keeps.

Section interface of :mod:`validation.benchmark`: :func:`run` and :func:`render`.

Examples
--------
``run(quick=True, sizes=TINY)`` takes a few seconds (``tests/test_bench.py``); the
report from given figures:

>>> row = {"what": "sweep", "points": 10, "traced_peak": 2.1e9, "traced_kept": 2.0e9, "maxrss": 2.3e9,
...        "rss_before": 2e8}
>>> print(render({"npoints": 10, "rows": [row]}).splitlines()[-1])
| `harmonic.sweep('all', ...)` Dataset | 2,100 | 2,000 | 100 | 1.050 | 2,300 | 200 |
"""

from __future__ import annotations

import json
import resource
import sys

import numpy as np

from .tools import env, load, run_python, systems

__all__ = ["run", "render", "SIZES", "TINY", "TITLE", "peak_rss", "child", "speed", "floor_arrays"]

TITLE = "Memory"

SIZES = {"full": {"npoints": 1_000_000, "repeats": 7}, "quick": {"npoints": 100_000, "repeats": 3}}

#: For tests.
TINY = {"npoints": 2000, "repeats": 1}

_LABELS = {"kernel": "`steady_response` per system (displacement + 3 powers), results kept",
           "sweep": "`harmonic.sweep('all', ...)` Dataset"}


def peak_rss() -> int:
    """This process's resident-set high-water mark [bytes]: ``VmHWM`` (Linux), else ``ru_maxrss``.

    ``ru_maxrss`` of a child started by ``subprocess`` keeps its parent's mark (Linux carries
    it over fork and exec); ``VmHWM`` belongs to the child's own address space.

    Examples
    --------
    >>> peak_rss() > 0
    True
    """
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    scale = 1 if sys.platform == "darwin" else 1024          # bytes on macOS, kB elsewhere
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale


def child(what: str, npoints: int) -> None:
    """Run in a child process: peak memory of ``what`` ("kernel" or "sweep") for 5 systems x ``npoints``; JSON out."""
    import tracemalloc

    import harmonic
    from harmonic.engine import compiled
    from harmonic.engine.steady import steady_response

    freq = np.linspace(0.1, 1000.0, npoints)
    sy = systems()
    if compiled.use_compiled(npoints):         # imports (numba, the cached kernel, xarray's lazy modules) are
        with env("HARMONIC_ENGINE", "numba"):   # not the sweep's memory: done before tracing ("RSS before")
            harmonic.sweep("all", freq[:1000])
            steady_response(*sy[0][1:4], 2 * np.pi * freq[:1000], sy[0][4])
    base = peak_rss()
    tracemalloc.start()
    if what == "kernel":
        kept = [steady_response(m, C, K, 2 * np.pi * freq, f) for _, m, C, K, f in sy]
    else:
        kept = harmonic.sweep("all", freq)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(json.dumps({"what": what, "points": npoints, "traced_peak": peak, "traced_kept": current,
                      "maxrss": peak_rss(), "rss_before": base, "kept_type": type(kept).__name__}))


def floor_arrays(V: int, N: int, F: int) -> list:
    """Fresh arrays of the sweep's sizes (4 x (V, N, F) float, (V, N, F) complex, (V, F)), each filled once."""
    arrays = [np.empty((V, N, F)) for _ in range(4)] + [np.empty((V, N, F), dtype=complex), np.empty((V, F))]
    for a in arrays:
        a.fill(1.0)
    return arrays


def speed(npoints: int, repeats: int) -> dict:
    """``harmonic.sweep('all', npoints)`` against writing the same bytes into fresh memory, interleaved, medians.

    The floor allocates the Dataset's arrays and fills each once (one thread,
    ``ndarray.fill``): every page is faulted in, as the sweep's are. The sweep runs
    warm (numba and the cached kernel loaded, imports done).
    """
    import harmonic

    from .tools import Timing, interleaved, release_memory

    freq = np.linspace(0.1, 1000.0, npoints)
    harmonic.sweep("all", freq[:min(npoints, 20_000)])
    with env("HARMONIC_ENGINE", "numba"):
        harmonic.sweep("all", freq[:1000])                 # numba loaded if installed
    ds = harmonic.sweep("all", freq)
    V, N = ds.sizes["variant"], ds.sizes["point"]
    nbytes = sum(v.nbytes for v in ds.data_vars.values())
    del ds
    release_memory()
    sweep, floor = interleaved([Timing("sweep", "", npoints * V), Timing("floor", "", npoints * V)],
                               [lambda: harmonic.sweep("all", freq), lambda: floor_arrays(V, N, npoints)],
                               repeats, cold=True)
    return {"sweep": sweep.median, "floor": floor.median, "nbytes": nbytes, "sweep_wall": sweep.wall,
            "floor_wall": floor.wall}


def run(*, quick: bool, sizes: dict | None = None, log=print) -> dict:
    """Both measurements, each in a child process, and the time against the write floor; ``sizes`` overrides
    :data:`SIZES`."""
    s = dict(sizes or SIZES["quick" if quick else "full"])
    npoints = s["npoints"]
    loads = [load()]
    log(f"  memory: 5 variants x {npoints:,} frequencies, time vs fresh-memory writes", flush=True)
    timing = speed(npoints, s.get("repeats", 3))
    log(f"  memory: sweep {timing['sweep'] * 1e3:.1f} ms, floor {timing['floor'] * 1e3:.1f} ms", flush=True)
    loads.append(load())
    log(f"  memory: 5 variants x {npoints:,} frequencies, in child processes", flush=True)
    rows = []
    for what in ("kernel", "sweep"):
        done = run_python(["-c", f"from validation.bench.memory import child; child({what!r}, {npoints})"])
        if done.returncode == 0:
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
        else:
            rows.append({"what": what, "points": npoints, "error": done.stderr.strip().splitlines()[-1:]})
    return {"npoints": npoints, "rows": rows, "load": load(), "timing": timing, "timing_load": loads}


def render(result: dict) -> str:
    """The section's Markdown (heading ``## Memory``)."""
    lines = [
        f"## {TITLE}",
        "",
        f"Peak memory for 5 variants x {result['npoints']:,} frequencies, each in a fresh child process: `traced` is "
        "tracemalloc's peak of the Python/numpy allocations, `kept` what the result holds at the end, `max RSS` the "
        "process high-water mark (including the interpreter and imports, `RSS before` the mark after the imports).",
        "",
        "| what | traced peak [MB] | kept [MB] | peak - kept (working memory) [MB] | peak / kept | max RSS [MB] | "
        "RSS before [MB] |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for row in result["rows"]:
        if "error" in row:
            lines.append(f"| {_LABELS[row['what']]} | failed: {row['error']} | | | | | |")
            continue
        mb = {k: row[k] / 1e6 for k in ("traced_peak", "traced_kept", "maxrss", "rss_before")}
        lines.append(f"| {_LABELS[row['what']]} | {mb['traced_peak']:,.0f} | {mb['traced_kept']:,.0f} | "
                     f"{mb['traced_peak'] - mb['traced_kept']:,.0f} | {row['traced_peak'] / row['traced_kept']:.3f} | "
                     f"{mb['maxrss']:,.0f} | {mb['rss_before']:,.0f} |")
    t = result.get("timing")
    if t:
        ratio = t["sweep"] / t["floor"]
        lines += [
            "",
            f"Time of the same sweep against the floor of writing its {t['nbytes'] / 1e9:.2f} GB into fresh memory "
            "(the Dataset's arrays allocated and each filled once, one thread), interleaved, freed memory given "
            f"back to the OS before each call, medians of {len(t['sweep_wall'])}; load (1 min) "
            f"{result['timing_load'][0]:.2f} at start, {result['timing_load'][-1]:.2f} at end. Goal: at most 1.5x "
            "the floor.",
            "",
            "| item | median [ms] | vs the floor |",
            "|---|---:|---:|",
            f"| fresh-memory write floor | {t['floor'] * 1e3:,.1f} | 1.00x |",
            f"| `harmonic.sweep('all', ...)`, warm | {t['sweep'] * 1e3:,.1f} | {ratio:.2f}x "
            f"({'met' if ratio <= 1.5 else 'not met'}) |",
        ]
    return "\n".join(lines) + "\n"
