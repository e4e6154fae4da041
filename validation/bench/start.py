"""Benchmark section: start-up in fresh processes (``import harmonic``, ``harmonic --help``, a small sweep).

Times, each in a new interpreter, round-robin (median of the repeats): the
bare interpreter (``python -c pass``, the baseline), ``import harmonic``,
``harmonic --help``, ``harmonic sweep --variants all --out FILE.nc`` (5 x 1000
frequencies, NetCDF written; neither xarray nor pandas imported), ``harmonic plot
FILE.nc`` of that sweep (its five figures) and ``harmonic.sweep`` of the five paper systems
at the benchmark's large size (with numba's cache, and once with an empty
cache: the compile after an install); and a fresh process's first consecutive
large sweeps, each against the baseline (batched ``np.linalg.solve``) timed in
the same process, with numba loaded by the current rule and at a quarter of
its load cost. Each figure is also given above the bare interpreter's time, and the modules each of the first three loads of
matplotlib, scipy.integrate, dask, distributed, numba, xarray and pandas are
listed (``tests/test_import.py`` asserts them).

Section interface of :mod:`validation.benchmark`: :func:`run` and :func:`render`.

Examples
--------
``run(quick=True, sizes=TINY)`` takes a few seconds (``tests/test_bench.py``); the
report from given times:

>>> from validation.bench.tools import Timing
>>> times = [("python -c pass", Timing("`python -c pass`", "", 1, wall=[0.03])),
...          ("import harmonic", Timing("`import harmonic`", "", 1, wall=[0.05]))]
>>> text = render({"load": [0.5, 0.7], "repeats": 1, "modules": {"import harmonic": []}, "timings": times})
>>> print(text.splitlines()[-1])
| `import harmonic` | 50.0 | 50.0 | 20.0 | 1.7x | < 300 ms: met | none |
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from .tools import Timing, interleaved, load, measure, ms, run_python

__all__ = ["run", "render", "SIZES", "TINY", "TITLE", "WATCHED", "TARGETS"]

TITLE = "Start-up"

SIZES = {"full": {"repeats": 9, "nfreq": 100_000, "compile": True, "first_calls": 6, "first_repeats": 5, "plot": True},
         "quick": {"repeats": 3, "nfreq": 10_000, "compile": False, "first_calls": 4, "first_repeats": 2,
                   "plot": True}}

#: For tests: one repeat, no large sweep, no plot.
TINY = {"repeats": 1, "nfreq": 0, "compile": False, "first_calls": 0, "first_repeats": 1, "plot": False}

#: A fresh process's consecutive sweeps, then the baseline (batched ``np.linalg.solve`` of the
#: displacements, 2048 frequencies per batch) in the same process; JSON of the times [s].
_FIRST = """
import json, sys, time
t0 = time.perf_counter()
import numpy as np, harmonic
from harmonic.engine import cost
from validation.bench.tools import baseline, systems
cost.PRELOAD = {preload!r}
f = np.linspace(0.1, 1000.0, {nfreq})
calls = []
for _ in range({calls}):
    t = time.perf_counter(); harmonic.sweep("all", f); calls.append(time.perf_counter() - t)
total = time.perf_counter() - t0
sy, w = systems(), 2 * np.pi * f
base = []
for _ in range(3):
    t = time.perf_counter(); baseline(sy, w, block=2048); base.append(time.perf_counter() - t)
print(json.dumps({{"calls": calls, "total": total, "baseline": sorted(base)[1], "numba": "numba" in sys.modules}}))
"""

#: Modules whose presence after each command is reported.
WATCHED = ("matplotlib", "scipy.integrate", "dask", "distributed", "numba", "xarray", "pandas")

#: Targets of the issue [s]: item -> bound.
TARGETS = {"import harmonic": 0.3, "harmonic --help": 0.25, "harmonic sweep --variants all": 1.0,
           "harmonic plot sweep.nc": 2.0}

_PROBE = ("import json, sys\nprint(json.dumps(sorted(m for m in {watched!r} if m in sys.modules)))")


def _cli(args: list[str]) -> str:
    return f"import sys\nfrom harmonic.cli import main\nrc = main({args!r})\nassert rc == 0, rc\n"


def _commands(out: Path, *, plot: bool = True) -> dict[str, str]:
    """Name -> Python code run by ``python -c`` (the console script does the same import and call).

    In this order: the plot draws the file the sweep writes.
    """
    return {"python -c pass": "pass",
            "import harmonic": "import harmonic",
            "harmonic --help": _cli(["--help"]),
            "harmonic sweep --variants all": _cli(["sweep", "--variants", "all", "--out", str(out)])} | (
        {"harmonic plot sweep.nc": _cli(["plot", str(out), "--out", str(out.with_name("figures")), "--quiet"])}
        if plot else {})


def run(*, quick: bool, sizes: dict | None = None, log=print) -> dict:
    """Time the start-up items (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    from .tools import repeats

    s = dict(sizes or SIZES["quick" if quick else "full"])
    reps = repeats(s["repeats"], quick=quick)
    res = {"load": [load()], "repeats": reps, "modules": {}, "timings": []}
    with tempfile.TemporaryDirectory() as tmp:
        commands = _commands(Path(tmp) / "sweep.nc", plot=s.get("plot", False))
        for name, code in commands.items():       # each command once, listing what it loads: the warm-up
            done = run_python(["-c", code + "\n" + _PROBE.format(watched=WATCHED)], check=True)
            if name != "python -c pass":
                res["modules"][name] = json.loads(done.stdout.strip().splitlines()[-1])
        timings = interleaved(
            [Timing(f"`{name}`", "fresh interpreter", 1) for name in commands],
            [lambda code=code: run_python(["-c", code], check=True) for code in commands.values()], reps, warmup=False)
    res["timings"] = list(zip(commands, timings))
    for name, t in res["timings"]:
        log(f"  start {name}: {ms(t.median)} ms", flush=True)
    if s["nfreq"]:
        code = f"import numpy as np, harmonic; harmonic.sweep('all', np.linspace(0.1, 1000.0, {s['nfreq']}))"
        work = f"5 systems x {s['nfreq']:,} frequencies"
        run_python(["-c", code], check=True)                 # fills numba's on-disk cache if it is empty
        t = measure(f"`harmonic.sweep` of {work} in a fresh process", work, 1,
                    lambda: run_python(["-c", code], check=True), reps, warmup=False,
                    note="interpreter, imports, the sweep (numba's import and the cached kernel's load included if "
                         "the compiled kernel runs)")
        res["timings"].append(("fresh sweep", t))
        log(f"  start fresh sweep: {ms(t.median)} ms", flush=True)
        if s["compile"]:
            def compile_once():
                with tempfile.TemporaryDirectory() as cache:
                    run_python(["-c", code], extra_env={"NUMBA_CACHE_DIR": cache}, check=True)

            t = measure("the same with an empty numba cache", work, 1, compile_once, min(reps, 3), warmup=False,
                        note="the first run after an install: the kernel is compiled")
            res["timings"].append(("empty cache", t))
            log(f"  start empty numba cache: {ms(t.median)} ms", flush=True)
    if s.get("first_calls"):
        res["first"] = _first_calls(s, log)
    res["load"].append(load())
    return res


def _first_calls(s: dict, log) -> dict:
    """Consecutive sweeps in fresh processes, numba loaded by the current rule (now) or at a quarter (early).

    Interleaved processes, ``first_repeats`` each; per call the median time and its ratio to the
    baseline timed in the same process (warm) afterwards.
    """
    import statistics

    from harmonic.engine.cost import PRELOAD

    runs = {"now": [], "early": []}
    loads = [load()]
    for _ in range(s["first_repeats"]):
        for key, preload in (("now", PRELOAD), ("early", 0.25)):
            code = _FIRST.format(preload=preload, nfreq=s["nfreq"], calls=s["first_calls"])
            runs[key].append(json.loads(run_python(["-c", code], check=True).stdout.strip().splitlines()[-1]))
    loads.append(load())
    out = {"load": loads, "nfreq": s["nfreq"], "repeats": s["first_repeats"]}
    for key, rs in runs.items():
        out[key] = {"calls": [statistics.median(r["calls"][i] for r in rs) for i in range(s["first_calls"])],
                    "ratios": [statistics.median(r["baseline"] / r["calls"][i] for r in rs)
                               for i in range(s["first_calls"])],
                    "total": statistics.median(r["total"] for r in rs),
                    "baseline": statistics.median(r["baseline"] for r in rs)}
        log(f"  start first calls ({key}): " + ", ".join(f"{t * 1e3:,.0f}" for t in out[key]["calls"]) + " ms",
            flush=True)
    return out


def render(result: dict) -> str:
    """The section's Markdown (heading ``## Start-up``)."""
    rows = dict(result["timings"])
    bare = rows["python -c pass"].median
    lines = [
        f"## {TITLE}",
        "",
        f"Each item in a fresh interpreter (`{Path(sys.executable).name} -c ...`; the `harmonic` console script "
        f"runs the same `harmonic.cli.main`), median of {result['repeats']} repeats round-robin after a warm-up; "
        f"load (1 min) {result['load'][0]:.2f} at start, {result['load'][-1]:.2f} at end. Baseline: the bare "
        "interpreter. Loaded: which of " + ", ".join(WATCHED) + " are in `sys.modules` afterwards.",
        "",
        "| item | median [ms] | min [ms] | above the bare interpreter [ms] | vs the bare interpreter | target | loaded |",
        "|---|---:|---:|---:|---:|---|---|",
    ]
    for name, t in result["timings"]:
        target = TARGETS.get(name)
        verdict = f"< {target * 1e3:,.0f} ms: {'met' if t.median < target else 'not met'}" if target else ""
        loaded = ", ".join(result["modules"].get(name, [])) or ("none" if name in result["modules"] else "")
        lines.append(f"| {t.label} | {ms(t.median)} | {ms(min(t.wall))} | {ms(t.median - bare)} | "
                     f"{t.median / bare:.1f}x | {verdict} | {loaded} |")
    first = result.get("first")
    if first:
        n = len(first["now"]["calls"])
        lines += [
            "",
            f"### First calls: {n} consecutive `harmonic.sweep('all', ...)` of 5 systems x {first['nfreq']:,} "
            "frequencies in a fresh process",
            "",
            f"Medians over {first['repeats']} fresh processes per rule, interleaved; load (1 min) "
            f"{first['load'][0]:.2f} at start, {first['load'][-1]:.2f} at end. Ratio: the baseline (batched "
            "`np.linalg.solve` of the displacements alone, timed warm in the same process afterwards) / the call "
            "(> 1: faster than the baseline). Current rule: numba (its import and the kernel's load from the "
            "on-disk cache) once the ski-rental regret reaches one load cost, the calls before on the numpy "
            "kernel; the alternative measured: at a quarter of it (numba in the first call).",
            "",
            "| rule | " + " | ".join(f"call {i + 1} [ms] (ratio)" for i in range(n)) + " | all calls + imports [s] |",
            "|---|" + "---:|" * (n + 1),
        ]
        for key, label in (("now", "current: numba at a regret of one load cost"),
                           ("early", "numba at a quarter of it")):
            r = first[key]
            cells = " | ".join(f"{t * 1e3:,.0f} ({q:.2f}x)" for t, q in zip(r["calls"], r["ratios"]))
            lines.append(f"| {label} | {cells} | {r['total']:.2f} |")
    return "\n".join(lines) + "\n"
