"""Benchmark section: the steady sweep against batched ``np.linalg.solve``, python-control and scipy.

Two tables, every figure a ratio to a baseline timed in the same run (median of
the repeats, the items of a table timed round-robin):

1. **The paper's five systems x 10^5 frequencies** (10^4 in a quick run):
   ``harmonic.sweep`` steady, everything in the Dataset, with the default engine,
   with one thread and with the numpy engine; the baseline, batched
   ``np.linalg.solve`` of the displacements alone (the stack ``D = K - w^2 M + i w C``
   built and solved); the displacement kernel alone (1 and 2 threads);
   ``np.linalg.solve`` alone on pre-built stacks; scipy.signal's transfer-function
   route; the sweep and the baseline again with cold memory (``malloc_trim``
   before each call, so every array is fresh); python-control's
   ``frequency_response`` (fewer repeats); and where ``harmonic.sweep`` spends
   its time (profile).
2. **Small and large sweeps**: the paper's five systems at 10^3 and 10^4
   frequencies in one ``harmonic.sweep`` call (as ``harmonic.sweep("all", ...)``
   does), one of them alone (``iso10068-z``: the fixed cost of a call, the
   Dataset included, against the smallest baseline), and test chains of n = 10
   to 80 points (``chain``: neighbours coupled; ``dense``: every pair coupled) at
   10^3 and 2 x 10^4 frequencies: one ``harmonic.sweep`` call per case against
   the baseline (in blocks of 2048 frequencies, which bounds its memory), and
   python-control and scipy where they are usable (n <= 10, up to 10^4
   frequencies).

Section interface of :mod:`validation.benchmark`: :func:`run` and :func:`render`.

Examples
--------
``run(quick=True, sizes=TINY)`` takes a few seconds (``tests/test_bench.py``). The
cases of table 2 in a quick run:

>>> [(name, F) for name, _, F, _ in _cases(SIZES["quick"])][:3]
[('paper (5 systems)', 1000), ('iso10068-z alone', 1000), ('chain-10', 1000)]
"""

from __future__ import annotations

import numpy as np

from .tools import (Timing, baseline, chain_model, control_route, env, interleaved, kernel, load, measure, ms,
                         model_systems, profile, rate, repeats, scipy_tf, solve_only, systems)

__all__ = ["run", "render", "SIZES", "TINY", "TITLE"]

TITLE = "Steady sweeps"

#: Work of a full and of a quick run: frequencies of table 1, and the cases of table 2.
SIZES = {
    "full": {"nfreq": 100_000, "repeats": 7, "control_repeats": 3, "paper_freqs": (1000, 10_000),
             "chains": (10, 20, 40, 80), "chain_freqs": (1000, 20_000), "sizes_repeats": 3,
             "dense_large": ((120, 1000), (160, 1000), (200, 1000), (160, 10_000))},
    "quick": {"nfreq": 10_000, "repeats": 3, "control_repeats": 1, "paper_freqs": (1000,),
              "chains": (10, 40), "chain_freqs": (1000, 5000), "sizes_repeats": 2,
              "dense_large": ((120, 1000), (200, 1000))},
}

#: Seconds of work (for tests).
TINY = {"nfreq": 600, "repeats": 1, "control_repeats": 1, "paper_freqs": (600,), "chains": (6,),
        "chain_freqs": (600,), "sizes_repeats": 1, "dense_large": ()}

#: Frequencies per batch of the baseline in table 2.
BLOCK = 2048

#: Cases of table 2 with at most this many lanes x n^2 (about a millisecond of work) ...
SHORT = 100_000

#: ... are repeated this many times more (their medians are otherwise at the mercy of a busy machine).
SHORT_REPEATS = 7


def _with(name: str, value: str, fn):
    def call():
        with env(name, value):
            return fn()

    return call


def _block(n: int) -> int:
    """Frequencies per batch of the baseline: :data:`BLOCK`, or fewer so that a stack ``D`` stays within 32 MB."""
    return max(16, min(BLOCK, 2**25 // (16 * n * n)))


def _blas(count, fn):
    """``fn()`` with at most ``count`` BLAS threads (None: the library's default)."""
    from harmonic.engine.blas import blas_threads

    with blas_threads(count):
        return fn()


def _kernels_run(fn) -> str:
    """The kernels one call of ``fn`` runs (watched at :mod:`harmonic.engine.steady`'s three batch kernels)."""
    from harmonic.engine import compiled, steady

    names = {"_numpy_batch": "numpy kernel", "_lapack_batch": "LAPACK",
             "_compiled_batch": f"compiled kernel (numba), {compiled.threads()} thread(s)"}
    seen: list[str] = []
    originals = {name: getattr(steady, name) for name in names}

    def spy(name):
        def call(*args, **kwargs):
            if names[name] not in seen:
                seen.append(names[name])
            return originals[name](*args, **kwargs)
        return call

    try:
        for name in names:
            setattr(steady, name, spy(name))
        fn()
    finally:
        for name, original in originals.items():
            setattr(steady, name, original)
    return " + ".join(seen) or "-"


def _engine_note(nfreq: int) -> str:
    """Which kernel a sweep of ``nfreq`` frequencies per model runs on (a label for the tables)."""
    from harmonic.engine import compiled

    try:
        if not compiled.use_compiled(nfreq):
            return "numpy kernel"
    except TypeError:                     # the engine choice takes more than the frequency count
        return "default engine"
    nt = compiled.threads()
    return f"compiled kernel (numba), {nt} thread{'s' if nt > 1 else ''}"


def _main_table(s: dict, quick: bool, log) -> dict:
    import control
    import scipy

    import harmonic
    from harmonic.engine.steady import dynamic_stiffness

    nfreq = s["nfreq"]
    reps = repeats(s["repeats"], quick=quick)
    freq = np.linspace(0.1, 1000.0, nfreq)
    w = 2 * np.pi * freq
    sy = systems()
    pts = len(sy) * nfreq
    work = f"5 systems x {nfreq:,} frequencies"
    timings = []

    def add(key, t):
        timings.append((key, t))
        log(f"  {key:>7} {t.label}: {ms(t.median)} ms", flush=True)
        return t

    stacks = [dynamic_stiffness(m, C, K, w) for _, m, C, K, f in sy]
    sweep = lambda: harmonic.sweep("all", freq)                       # noqa: E731
    one_thread = _with("HARMONIC_NUM_THREADS", "1", sweep)
    rows = [("1", Timing("`harmonic.sweep` steady, everything in the Dataset", work, pts,
                         note=f"default engine: {_engine_note(nfreq)}"), sweep),
            ("1a", Timing("`harmonic.sweep` steady with `HARMONIC_NUM_THREADS=1`", work, pts, note="one thread"),
             one_thread),
            ("1b", Timing("`harmonic.sweep` steady with `HARMONIC_ENGINE=numpy`", work, pts, note="the numpy kernel"),
             _with("HARMONIC_ENGINE", "numpy", sweep)),
            ("2", Timing("baseline: batched `np.linalg.solve`, displacements alone", work, pts,
                         note="D stack built and solved"), lambda: baseline(sy, w)),
            ("2a", Timing("`harmonic.engine.steady.displacement` (numpy kernel), displacements alone", work, pts),
             lambda: kernel(sy, w)),
            ("2b", Timing("the numpy kernel with 2 threads (`HARMONIC_NUM_THREADS=2`)", work, pts,
                          note="opt-in; default is 1 thread"), lambda: kernel(sy, w, threads=2)),
            ("2c", Timing("`np.linalg.solve` alone on pre-built D stacks", work, pts, note="the stack build not timed"),
             lambda: solve_only(stacks, sy)),
            ("3b", Timing(f"scipy {scipy.__version__} `signal.ss2tf` + `signal.freqs` (TF route)", work, pts,
                          note="loses accuracy towards 1 kHz, see Accuracy"), lambda: scipy_tf(sy, w))]
    for (key, _, _), t in zip(rows, interleaved([r[1] for r in rows], [r[2] for r in rows], reps)):
        add(key, t)
    del stacks
    cold_rows = [("1-cold", Timing("item 1, cold memory", work, pts, note="`malloc_trim` before each call"), sweep),
                 ("1a-cold", Timing("item 1a (one thread), cold memory", work, pts, note="`malloc_trim` before each call"),
                  one_thread),
                 ("2-cold", Timing("item 2, cold memory", work, pts, note="`malloc_trim` before each call"),
                  lambda: baseline(sy, w))]
    cold = interleaved([r[1] for r in cold_rows], [r[2] for r in cold_rows], reps, cold=True)
    for (key, _, _), t in zip(cold_rows, cold):
        t.ref = cold[-1]
        add(key, t)
    cr = repeats(s["control_repeats"], quick=quick)
    add("3a", measure(f"python-control {control.__version__} `frequency_response`", work, pts,
                      lambda: control_route(sy, w), cr, warmup=False,
                      note=f"{cr} repeat{'s' if cr > 1 else ''}, no warm-up (a Python loop over frequencies)"))
    return {"nfreq": nfreq, "repeats": reps, "timings": timings, "profile": profile(sweep),
            "dataset_mb": harmonic.sweep("all", freq).nbytes / 1e6}


def _cases(s: dict):
    """(name, models, frequencies, with the other libraries) of table 2."""
    from harmonic.catalog import PAPER, load as load_model

    paper = [load_model(name) for name in PAPER]
    for F in s["paper_freqs"]:
        yield "paper (5 systems)", paper, F, F <= 10_000
        yield f"{PAPER[0]} alone", paper[:1], F, F <= 10_000
    for dense in (False, True):
        for n in s["chains"]:
            for F in s["chain_freqs"]:
                yield f"{'dense' if dense else 'chain'}-{n}", [chain_model(n, dense=dense)], F, n <= 10 and F <= 10_000
    for n, F in s.get("dense_large", ()):         # where LAPACK takes over from the compiled kernel
        yield f"dense-{n}", [chain_model(n, dense=True)], F, False


def _sizes_table(s: dict, quick: bool, log) -> list[dict]:
    import harmonic

    reps = repeats(s["sizes_repeats"], quick=quick)
    rows = []
    for name, models, F, others in _cases(s):
        freq = np.linspace(0.1, 1000.0, F)
        w = 2 * np.pi * freq
        sy = model_systems(models)
        pts = len(sy) * F
        work = f"{name}, {F:,} f"
        n = sorted({m.n for m in models})
        r = reps * SHORT_REPEATS if pts * n[-1] ** 2 <= SHORT else reps     # a millisecond: more repeats
        big = n[-1] >= 100                          # the baseline with one BLAS thread (see render)
        sweep, base = interleaved([Timing("sweep", work, pts), Timing("baseline", work, pts)],
                                  [lambda: harmonic.sweep(models, freq),        # one call, as a user makes it
                                   lambda: _blas(1 if big else None, lambda: baseline(sy, w, block=_block(n[-1])))],
                                  r)
        row = {"case": name, "n": n[0] if len(n) == 1 else f"{n[0]}-{n[-1]}", "F": F, "sweep": sweep, "baseline": base,
               "engine": _kernels_run(lambda: harmonic.sweep(models, freq)), "repeats": r, "one_blas": big}
        if others:
            row["control"] = measure("python-control", work, pts, lambda: control_route(sy, w), 1, warmup=False)
            row["scipy"] = measure("scipy", work, pts, lambda: scipy_tf(sy, w), reps)
        rows.append(row)
        log(f"  sizes {work}: sweep {ms(sweep.median)} ms, baseline {ms(base.median)} ms "
            f"({base.median / sweep.median:.2f}x)", flush=True)
    return rows


def run(*, quick: bool, sizes: dict | None = None, log=print) -> dict:
    """Time both tables (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    s = dict(sizes or SIZES["quick" if quick else "full"])
    res = {"load": [load()]}
    log(f"  steady: 5 systems x {s['nfreq']:,} frequencies", flush=True)
    res |= _main_table(s, quick, log)
    res["sizes"] = _sizes_table(s, quick, log)
    res["load"].append(load())
    return res


def _by(res: dict, key: str) -> Timing | None:
    return dict(res["timings"]).get(key)


def render(result: dict) -> str:
    """The section's Markdown (heading ``## Steady sweeps``)."""
    res = result
    base = _by(res, "2")
    keys = [k for k, _ in res["timings"]]
    lines = [
        f"## {TITLE}",
        "",
        f"Load (1 min) {res['load'][0]:.2f} at start, {res['load'][-1]:.2f} at end of this section.",
        "",
        f"### The paper's five systems x {res['nfreq']:,} frequencies",
        "",
        f"Median of {res['repeats']} repeats after a warm-up. Items {', '.join(k for k in keys if '-' not in k and k != '3a')} "
        "are timed round-robin so that they see the same machine state; the cold items repeat theirs round-robin with "
        "the freed heap memory given back to the OS (`malloc_trim`) before every call, so that every array they "
        "allocate page-faults on first write, and their ratio is to 2-cold. The CPU column is this process's CPU time "
        "(summed over its threads). Ratio = baseline time / item time (> 1: faster than the baseline, item 2). "
        "Frequencies linearly spaced 0.1 Hz-1 kHz.",
        "",
        "| # | item | work | median wall [ms] | min wall [ms] | median CPU [ms] | points/s | "
        "ratio to baseline (wall) | ratio (CPU) | note |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for key, t in res["timings"]:
        ref = t.ref or base
        rcpu = f"{ref.cpu_median / t.cpu_median:.2f}x" if t.cpu_median > 0 and key != "2b" else "-"
        lines.append(f"| {key} | {t.label} | {t.work} | {ms(t.median)} | {ms(min(t.wall, default=float('nan')))} | "
                     f"{ms(t.cpu_median)} | {rate(t.rate)} | {ref.median / t.median:.2f}x | {rcpu} | {t.note} |")
    sweep = _by(res, "1")
    cold, cold_base = _by(res, "1-cold"), _by(res, "2-cold")
    lines += [
        "",
        f"- `harmonic.sweep` (everything in the Dataset) vs the displacements alone by `np.linalg.solve`: "
        f"**{base.median / sweep.median:.2f}x** wall; cold memory **{cold_base.median / cold.median:.2f}x**; "
        f"one thread **{base.median / _by(res, '1a').median:.2f}x**; the numpy kernel alone (2a) "
        f"**{base.median / _by(res, '2a').median:.2f}x**; against `np.linalg.solve` alone on pre-built stacks (2c) "
        f"**{_by(res, '2c').median / sweep.median:.2f}x**.",
        f"- Against the other libraries on the same work: **{_by(res, '3a').median / sweep.median:,.0f}x** faster than "
        f"python-control (3a), **{_by(res, '3b').median / sweep.median:.1f}x** faster than scipy's transfer-function "
        "route (3b, which also loses accuracy towards 1 kHz, see Accuracy).",
    ]
    lines += [
        f"- The Dataset holds {res['dataset_mb']:,.0f} MB.",
        "",
        "#### Where `harmonic.sweep` spends its time (profile right after the table, per call, mean of 3)",
        "",
        "| function | calls | own time [ms] |",
        "|---|---:|---:|",
        *(f"| `{name}` | {calls} | {t:.1f} |" for name, calls, t in res["profile"]),
        "",
        "### Small and large sweeps",
        "",
        "One `harmonic.sweep` call per case (all its systems, the whole Dataset) against the baseline (batched "
        f"`np.linalg.solve` of the displacements, {BLOCK} frequencies per batch, fewer where a stack would exceed "
        "32 MB: 327 at n = 80, 52-145 at n = 120-200; OpenBLAS's default threads) on the same systems, round-robin, "
        "medians; python-control and scipy's "
        "transfer-function route where they are usable. `chain-n`: a grounded chain of n points driven at its "
        "free end; `dense-n`: the same with every pair of points coupled (`validation.bench.tools.chain_model`). "
        "Ratio = baseline time / item time. From n = 100 (marked *) the baseline runs with one BLAS thread, "
        "the stronger baseline there: with OpenBLAS's default two threads on these small matrices it took 35.8 s "
        "for dense-120 x 1,000 at load 5-8 (the sweep 0.82 s, 44x), the threads waiting for each other. The "
        "sweep's LAPACK path runs one BLAS thread per kernel thread.",
        "",
        "| case | n | frequencies | engine | repeats | sweep [ms] | baseline [ms] | sweep vs baseline | "
        "python-control vs baseline | scipy TF vs baseline |",
        "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in res["sizes"]:
        b = r["baseline"].median
        other = [f"{b / r[k].median:.2f}x" if k in r else "-" for k in ("control", "scipy")]
        star = "*" if r.get("one_blas") else ""
        lines.append(f"| {r['case']} | {r['n']} | {r['F']:,} | {r['engine']} | {r.get('repeats', '-')} | "
                     f"{ms(r['sweep'].median)} | {ms(b)}{star} | **{b / r['sweep'].median:.2f}x** | {other[0]} | "
                     f"{other[1]} |")
    return "\n".join(lines) + "\n"
