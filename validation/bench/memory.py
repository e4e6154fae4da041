"""Benchmark section: peak memory of a large steady sweep (5 variants x 10^6 frequencies), in child processes.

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

__all__ = ["run", "render", "SIZES", "TINY", "TITLE", "peak_rss", "child"]

TITLE = "Memory"

SIZES = {"full": {"npoints": 1_000_000}, "quick": {"npoints": 100_000}}

#: For tests.
TINY = {"npoints": 2000}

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


def run(*, quick: bool, sizes: dict | None = None, log=print) -> dict:
    """Both measurements, each in a child process; ``sizes`` overrides :data:`SIZES`."""
    npoints = dict(sizes or SIZES["quick" if quick else "full"])["npoints"]
    log(f"  memory: 5 variants x {npoints:,} frequencies, in child processes", flush=True)
    rows = []
    for what in ("kernel", "sweep"):
        done = run_python(["-c", f"from validation.bench.memory import child; child({what!r}, {npoints})"])
        if done.returncode == 0:
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
        else:
            rows.append({"what": what, "points": npoints, "error": done.stderr.strip().splitlines()[-1:]})
    return {"npoints": npoints, "rows": rows, "load": load()}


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
    return "\n".join(lines) + "\n"
