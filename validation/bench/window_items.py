"""Benchmark section: the window measure on the paper's 20 cases, against the time-domain module.

(``validation/bench/window.py`` measures it against n and F.)
Times ``harmonic.engine.window.window_powers`` for the paper's 20 cases (5
systems x 16/30/60/90 Hz, T = 300 s), ``harmonic.sweep(..., window=300)`` on
them (whole Dataset), and ``validation.simulate`` (the paper's LSODA protocol)
on one case; the ratio is the time-domain run's time per case over the window
measure's.

Section interface of :mod:`validation.benchmark`: :func:`run` and :func:`render`.

Examples
--------
>>> result = run(quick=True, sizes=TINY, log=lambda *a, **k: None)
>>> render(result).startswith("## Window measure"), [key for key, _ in result["timings"]]
(True, ['4a', '4b'])
"""

from __future__ import annotations

import numpy as np

from .tools import load, measure, ms, profile, repeats, systems

__all__ = ["run", "render", "SIZES", "TINY", "TITLE"]

TITLE = "Window measure, the paper's 20 cases"

PAPER_FREQUENCIES = (16.0, 30.0, 60.0, 90.0)
WINDOW = 300.0

SIZES = {"full": {"repeats": 9, "time_domain": True}, "quick": {"repeats": 3, "time_domain": True}}

#: For tests: no time-domain run (about 10 s).
TINY = {"repeats": 1, "time_domain": False}


def _cases(args):
    from harmonic.engine.window import window_powers

    return [window_powers(*a, WINDOW) for a in args]


def run(*, quick: bool, sizes: dict | None = None, log=print) -> dict:
    """Time the window items (see the module docstring); ``sizes`` overrides :data:`SIZES`."""
    import harmonic

    s = dict(sizes or SIZES["quick" if quick else "full"])
    reps = repeats(s["repeats"], quick=quick)
    args = [(m, C, K, 2 * np.pi * np.array(PAPER_FREQUENCIES), f) for _, m, C, K, f in systems()]
    res = {"load": [load()], "timings": []}
    t = measure("`harmonic.engine.window.window_powers`, the paper's 20 cases (T = 300 s)", "5 systems x 4 f", 20,
                lambda: _cases(args), reps)
    res["timings"].append(("4a", t))
    res["timings"].append(("4b", measure("`harmonic.sweep(..., window=300)`, the 20 cases, whole Dataset",
                                         "5 systems x 4 f", 20,
                                         lambda: harmonic.sweep("all", PAPER_FREQUENCIES, window=WINDOW), reps)))
    if s["time_domain"]:
        from validation.simulate import simulate

        case, freq = "dong2007-v1", 90.0
        td = measure("time domain: `validation.simulate` (settings='paper')", f"{case} at {freq:g} Hz, 300 s from rest",
                     1, lambda: simulate(case, freq, WINDOW, settings="paper"), 1, warmup=False,
                     note="the paper's protocol (LSODA, rtol 1e-3); one run")
        res["timings"].append(("4c", td))
    for key, t in res["timings"]:
        log(f"  window {key} {t.label}: {ms(t.median)} ms", flush=True)
    res["profile"] = profile(lambda: _cases(args))
    res["load"].append(load())
    return res


def render(result: dict) -> str:
    """The section's Markdown (heading ``## Window measure ...``)."""
    rows = dict(result["timings"])
    per_case = rows["4a"].median / 20
    lines = [
        f"## {TITLE}",
        "",
        f"Medians; load (1 min) {result['load'][0]:.2f} at start, {result['load'][-1]:.2f} at end. Ratio: the "
        "time-domain run's time per case (item 4c) / the item's time per case.",
        "",
        "| # | item | work | median [ms] | per case [ms] | time domain / item, per case | note |",
        "|---|---|---|---:|---:|---:|---|",
    ]
    for key, t in result["timings"]:
        each = t.median / t.points
        ratio = f"{rows['4c'].median / each:,.0f}x" if "4c" in rows else "-"
        lines.append(f"| {key} | {t.label} | {t.work} | {ms(t.median)} | {ms(each)} | {ratio} | {t.note} |")
    lines += ["", f"- Window measure per (model, frequency): **{ms(per_case)} ms**.", "",
              "#### Where the window measure spends its time (profile of the 20 cases, mean of 3 runs)", "",
              "| function | calls | own time [ms] |", "|---|---:|---:|",
              *(f"| `{name}` | {calls} | {t:.1f} |" for name, calls, t in result["profile"])]
    return "\n".join(lines) + "\n"
