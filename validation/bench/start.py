"""Benchmark section: start-up in fresh processes (``import harmonic``, ``harmonic --help``, a small sweep).

Times, each in a new interpreter, round-robin (median of the repeats): the
bare interpreter (``python -c pass``, the baseline), ``import harmonic``,
``harmonic --help``, ``harmonic sweep --variants all --out FILE.nc`` (5 x 1000
frequencies, NetCDF written) and ``harmonic.sweep`` of the five paper systems
at the benchmark's large size (with numba's cache, and once with an empty
cache: the compile after an install). Each figure is also given above the bare
interpreter's time, and the modules each of the first three loads of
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

SIZES = {"full": {"repeats": 9, "nfreq": 100_000, "compile": True},
         "quick": {"repeats": 3, "nfreq": 10_000, "compile": False}}

#: For tests: one repeat, no large sweep.
TINY = {"repeats": 1, "nfreq": 0, "compile": False}

#: Modules whose presence after each command is reported.
WATCHED = ("matplotlib", "scipy.integrate", "dask", "distributed", "numba", "xarray", "pandas")

#: Targets of the issue [s]: item -> bound.
TARGETS = {"import harmonic": 0.3, "harmonic --help": 0.25, "harmonic sweep --variants all": 1.0}

_PROBE = ("import json, sys\nprint(json.dumps(sorted(m for m in {watched!r} if m in sys.modules)))")


def _cli(args: list[str]) -> str:
    return f"import sys\nfrom harmonic.cli import main\nrc = main({args!r})\nassert rc == 0, rc\n"


def _commands(out: Path) -> dict[str, str]:
    """Name -> Python code run by ``python -c`` (the console script does the same import and call)."""
    return {"python -c pass": "pass",
            "import harmonic": "import harmonic",
            "harmonic --help": _cli(["--help"]),
            "harmonic sweep --variants all": _cli(["sweep", "--variants", "all", "--out", str(out)])}


def run(*, quick: bool, sizes: dict | None = None, log=print) -> dict:
    """Time the start-up items (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    from .tools import repeats

    s = dict(sizes or SIZES["quick" if quick else "full"])
    reps = repeats(s["repeats"], quick=quick)
    res = {"load": [load()], "repeats": reps, "modules": {}, "timings": []}
    with tempfile.TemporaryDirectory() as tmp:
        commands = _commands(Path(tmp) / "sweep.nc")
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
    res["load"].append(load())
    return res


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
    return "\n".join(lines) + "\n"
