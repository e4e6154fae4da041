"""Benchmark: assessing a recording, from a CSV file and from memory, against polars + sosfilt.

A 3-axis recording (full: 10 min at 10 kHz, 18 M samples; quick: 30 s) written
as CSV (time and x, y, z). Three items, round-robin, medians of repeats:

- *assess from the CSV*: :meth:`harmonic.Recording.read` and
  :func:`harmonic.exposure` (a_hw per axis, a_hv, A(8), impulsiveness, running
  a_hw; no spectra), every check included; the full-size file (393 MB) is over
  256 MiB, so it is read in pieces (blocks of whole lines parsed by polars one
  piece ahead in a thread while the compiled pass filters the last one);
- *the floor*: ``polars.read_csv`` of the same file plus
  :func:`scipy.signal.sosfilt` of the same four sections over the three axes;
- *loaded whole*: the same with the whole file read into memory (``memory=2**31``;
  by default a file over 256 MiB is read in pieces on every pass); and, in fresh processes, the peak memory of each way above
  that of its imports (the resident set's high-water mark after the work less
  the one before it);
- *from memory*: :func:`harmonic.exposure` of the array, in samples per second
  of one core (the pass is single-threaded; CPU time is quoted).
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time

import numpy as np

__all__ = ["run", "render", "SIZES", "TINY", "TITLE"]

TITLE = "Exposure from a recording"
SIZES = {"full": {"seconds": 600.0, "rate": 10_000.0, "repeats": 3, "peaks": True},
         "quick": {"seconds": 30.0, "rate": 10_000.0, "repeats": 2, "peaks": True}}
#: The test suite's size (no fresh processes for the peak memory).
TINY = {"seconds": 2.0, "rate": 10_000.0, "repeats": 1, "peaks": False}

_PEAK = """
import sys, numpy as np
path, what = sys.argv[1], sys.argv[2]
def peak():                          # VmHWM: this address space's high-water mark (ru_maxrss survives exec)
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
import polars as pl
from scipy.signal import sosfilt
import harmonic
from harmonic.digital import wh_sos
if what != "floor":                  # imports and the compiled pass loaded before the baseline
    harmonic.exposure(harmonic.Recording(np.zeros((3, 20000)), 10000.0), durations=1.0, spectra=False)
base = peak()
if what == "floor":
    x = pl.read_csv(path).select(["x", "y", "z"]).to_numpy().T
    y = sosfilt(np.array(wh_sos(10000.0)), x, axis=-1)
else:
    r = harmonic.Recording.read(path, memory=2**31 if what == "whole" else harmonic.recording.MEMORY)
    harmonic.exposure(r, durations=1.0, spectra=False)
print(base, peak())
"""

def _write(path: str, seconds: float, rate: float) -> int:
    import polars as pl

    from harmonic.synthetic import grinder

    r = grinder(seconds=seconds, rate=rate)
    t = np.arange(r.shape[1]) / rate
    pl.DataFrame({"time": t, "x": r.samples[0], "y": r.samples[1], "z": r.samples[2]}).write_csv(path)
    return r.shape[0] * r.shape[1]


def run(*, quick: bool, sizes: dict | None = None) -> dict:
    """Time the items (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    import harmonic
    import polars as pl
    from scipy.signal import sosfilt

    from harmonic.digital import wh_sos

    from .tools import load, repeats as repeat_count, run_python

    s = dict(sizes or SIZES["quick" if quick else "full"])
    reps = repeat_count(s["repeats"], quick=quick)
    loads = [load()]
    sos = np.array(wh_sos(s["rate"]))
    times = {k: [] for k in ("csv", "floor", "whole", "memory", "memory_cpu")}
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "recording.csv")
        n = _write(path, s["seconds"], s["rate"])
        size = os.path.getsize(path)

        def ours():
            return harmonic.exposure(harmonic.Recording.read(path), durations=1.0, spectra=False)

        def floor():
            x = pl.read_csv(path).select(["x", "y", "z"]).to_numpy().T
            return sosfilt(sos, x, axis=-1)

        def whole():
            return harmonic.exposure(harmonic.Recording.read(path, memory=2**31), durations=1.0, spectra=False)

        rec = harmonic.Recording(harmonic.Recording.read(path, memory=2**31).values(), s["rate"])
        lazy = not harmonic.Recording.read(path).in_memory
        ours(), floor(), whole()                                    # warm-up: imports, compiled pass
        for _ in range(reps):
            for key, fn in (("csv", ours), ("floor", floor), ("whole", whole)):
                t = time.perf_counter()
                fn()
                times[key].append(time.perf_counter() - t)
            c, t = time.process_time(), time.perf_counter()
            harmonic.exposure(rec, durations=1.0, spectra=False)
            times["memory"].append(time.perf_counter() - t)
            times["memory_cpu"].append(time.process_time() - c)
        peaks = {}
        for what in ("floor", "csv", "whole") if s.get("peaks", True) else ():
            out = run_python(["-c", _PEAK, path, what])
            base, top = (int(v) for v in out.stdout.split()[-2:]) if out.returncode == 0 else (0, float("nan"))
            peaks[what] = top - base
    loads.append(load())
    med = {k: statistics.median(v) for k, v in times.items()}
    return {"lazy": lazy, "samples": n, "bytes": size, "seconds": s["seconds"], "rate": s["rate"], "repeats": reps,
            "load": loads, "median": med, "peaks": peaks}


def render(result: dict) -> str:
    """The section as markdown (heading ``## Exposure from a recording``)."""
    r = result
    m = r["median"]
    p = {k: "-" if r["peaks"].get(k) is None or r["peaks"][k] != r["peaks"][k] else f"{r['peaks'][k] / 1e6:.0f}"
         for k in ("floor", "csv", "whole")}
    n = r["samples"]
    return "\n".join([
        f"## {TITLE}",
        "",
        f"A 3-axis recording, {r['seconds'] / 60:.3g} min at {r['rate']:g} Hz ({n / 1e6:.3g} M samples; the synthetic "
        f"grinder), as a {r['bytes'] / 1e6:.0f} MB CSV. Medians of {r['repeats']} round-robin repeats, load "
        f"{r['load'][0]:.2f} to {r['load'][-1]:.2f} (2 cores). Assessment: `Recording.read` + `harmonic.exposure` "
        "(a_hw, a_hv, A(8), impulsiveness weighted and unweighted, running a_hw; spectra off). Floor: "
        "`polars.read_csv` + `scipy.signal.sosfilt` of the same four sections.",
        "",
        "| item | time [s] | vs the floor | peak memory above the imports, fresh process [MB] |",
        "|---|---:|---:|---:|",
        f"| assess from the CSV ({'read in pieces: the file is over 256 MiB' if r['lazy'] else 'in memory'}) | "
        f"{m['csv']:.2f} | {m['csv'] / m['floor']:.2f}x | {p['csv']} |",
        f"| assess from the CSV, loaded whole (memory=2 GiB) | {m['whole']:.2f} | {m['whole'] / m['floor']:.2f}x | "
        f"{p['whole']} |",
        f"| floor: polars read + sosfilt | {m['floor']:.2f} | 1x | {p['floor']} |",
        f"| assess from an in-memory array | {m['memory']:.3f} | | |",
        "",
        f"From memory: {n / m['memory'] / 1e6:.0f} M samples/s wall, {n / m['memory_cpu'] / 1e6:.0f} M samples/s "
        "per core of CPU time (the pass is one thread).",
        "",
    ])
