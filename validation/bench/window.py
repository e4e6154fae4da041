"""Benchmark section: the window measure from rest (``harmonic.engine.window``) against n and F.

Every figure is a ratio, in the same run, to the baseline on the same systems: a
batched ``np.linalg.solve`` of the stack ``D = K - w^2 M + i w C`` (the steady
displacements alone). Times are medians of repeats; the machine load
(``/proc/loadavg``) is recorded before and after. Peak memory is the tracemalloc
peak of one call (numpy reports its buffers to tracemalloc). Models: the five
paper systems (catalog) and chains of n points built by :func:`chain`.

``run(quick=...)`` returns a dict; ``render(result)`` the markdown section for
``reports/performance.md``.

Examples
--------
>>> m, C, K, f = chain(3)
>>> m.shape, C.shape, float(f[-1])
((3,), (3, 3), 200.0)
"""

from __future__ import annotations

import os
import statistics
import time
import tracemalloc

import numpy as np

__all__ = ["chain", "run", "render", "HEADING", "SIZES", "TINY", "TITLE"]

TITLE = "Window measure from rest (T = 300 s)"
HEADING = f"## {TITLE}"

#: Sizes per run: paper models' frequency counts, chain sizes, repeats, and the n = 40 time-stepping comparison.
SIZES = {"full": {"paper_F": (200, 2000, 10_000), "chains": (3, 4, 8, 12, 20, 40), "repeats": 3, "simulate": True,
                  "scaling": (10, 20, 40), "dense": True},
         "quick": {"paper_F": (200, 2000), "chains": (3, 4, 8, 12), "repeats": 1, "simulate": False,
                   "scaling": (10, 20), "dense": False}}

#: For tests: the smallest cases only.
TINY = {"paper_F": (200,), "chains": (3,), "repeats": 1, "simulate": False, "scaling": (3, 4), "dense": False}
#: Frequencies of the scaling rows (chains of n points, 1 Hz to 1 kHz).
SCALING_F = 200
T_WINDOW = 300.0


def _chain_values(n: int):
    """Masses [kg], stiffnesses [N/m] and dampings [N s/m] of the chain's points and elements (distinct values)."""
    i = np.arange(n)
    m = 0.2 + 0.6 * (i + 1) / n + 0.05 * np.sin(i)
    k = 2e4 * (1.0 + 0.3 * np.cos(1.7 * i))
    c = 40.0 * (1.0 + 0.5 * np.sin(0.9 * i) ** 2)
    return m, k, c


def chain(n: int, *, force: float = 200.0):
    """A chain ground - p1 - ... - pn of n points, the force on pn (distinct, hand-arm-like values).

    Returns ``(m, C, K, f)``: masses [kg] (n,), damping [N s/m] and stiffness [N/m]
    matrices (n, n), force amplitudes [N] (n,).
    """
    from harmonic.sweep import model_arrays

    m, C, K = model_arrays(chain_model(n))
    f = np.zeros(n)
    f[-1] = force
    return m, C, K, f


def chain_model(n: int):
    """The chain of :func:`chain` as a :class:`harmonic.Model` (element e joins p(e) and p(e+1), p0 = ground)."""
    from harmonic import Element, Model, Point

    m, k, c = _chain_values(n)
    points = tuple(Point(f"p{i + 1}", f"p{i + 1}", float(m[i])) for i in range(n))
    elements = tuple(Element(("ground" if e == 0 else f"p{e}", f"p{e + 1}"), k=float(k[e]), c=float(c[e]))
                     for e in range(n))
    return Model(name=f"chain{n}", id=f"chain{n}", drive=f"p{n}", points=points, elements=elements, tool_mass=0.0)


def _load() -> str:
    try:
        with open("/proc/loadavg", encoding="ascii") as fh:
            return " ".join(fh.read().split()[:3])
    except OSError:  # pragma: no cover - not Linux
        return "n/a"


def _median(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _solve(systems, omega):
    for m, C, K, f in systems:
        w = omega[:, None, None]
        D = K - w**2 * np.diag(m) + 1j * w * C
        np.linalg.solve(D, np.broadcast_to(f.astype(complex), (omega.size, m.size))[..., None])


def _window(systems, omega):
    from harmonic.engine.window import window_powers

    redo = 0
    for m, C, K, f in systems:
        redo += int(window_powers(m, C, K, omega, f, T_WINDOW)["recomputed"].sum())
    return redo


def _peak(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _paper():
    import harmonic
    from harmonic.sweep import model_arrays

    out = []
    for v in harmonic.PAPER:
        model = harmonic.load(v)
        m, C, K = model_arrays(model)
        f = np.zeros(model.n)
        f[model.drive_index] = 200.0
        out.append((m, C, K, f))
    return out


def _case(label, systems, F, repeats, *, memory=True):
    omega = 2 * np.pi * np.geomspace(1.0, 1000.0, F)
    _window(systems, omega[:2])                       # warm-up (imports, caches)
    t_solve = _median(lambda: _solve(systems, omega), repeats)
    t_win = _median(lambda: _window(systems, omega), repeats)
    points = len(systems) * F
    row = {"case": label, "F": F, "points": points, "solve_s": t_solve, "window_s": t_win,
           "ratio": t_win / t_solve, "us_per_point": 1e6 * t_win / points,
           "recomputed": _window(systems, omega[: min(F, 200)])}
    if memory:
        row["peak_bytes"] = _peak(lambda: _window(systems, omega))
    return row


def _simulate_n40(T: float = T_WINDOW) -> dict:
    """validation.simulate (time stepping) against the closed form for a 40-point chain at one frequency."""
    from harmonic.engine.window import window_powers
    from validation.simulate import simulate

    n, freq = 40, 30.0
    m, C, K, f = chain(n)
    t0 = time.perf_counter()
    ds = simulate(chain_model(n), [freq], T, tool_mass=0.0)
    t_sim = time.perf_counter() - t0
    t0 = time.perf_counter()
    p = window_powers(m, C, K, 2 * np.pi * freq, f, T)
    t_win = time.perf_counter() - t0
    dev = max(float(np.nanmax(np.abs(ds[k].values[0, 0] / p[k] - 1))) for k in ("inertia", "loss", "elasticity"))
    return {"n": n, "F": 1, "T": T, "frequency": freq, "simulate_s": t_sim, "window_s": t_win,
            "speedup": t_sim / t_win, "max_rel_dev": dev}


def _dense_window(system, omega):
    """The window measure with the dense P2^2 kernel (no low-rank factor): the path before the factor."""
    import harmonic.engine.window as window

    saved = window.LOW_RANK
    window.LOW_RANK = 0.0
    try:
        return _window([system], omega)
    finally:
        window.LOW_RANK = saved


def _scaling(sizes, repeats: int, *, dense: bool) -> dict:
    """Chains of n points x :data:`SCALING_F` frequencies: time, peak memory, ratio to the solve, exponents.

    The window measure and the batched solve alternate within each repeat (medians); the
    exponent is the least-squares slope of log(time) against log(n) over ``sizes``, and
    between the two largest sizes. ``dense``: also the dense-kernel path at the largest n.
    """
    omega = 2 * np.pi * np.geomspace(1.0, 1000.0, SCALING_F)
    rows = []
    for n in sizes:
        system = chain(n)
        _window([system], omega[:2])                       # warm-up
        t_s, t_w = [], []
        for _ in range(repeats if n < 40 else max(1, min(repeats, 3))):
            t0 = time.perf_counter()
            _solve([system], omega)
            t_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            redo = _window([system], omega)
            t_w.append(time.perf_counter() - t0)
        t_s, t_w = statistics.median(t_s), statistics.median(t_w)
        rows.append({"case": f"chain n = {n}", "n": n, "F": SCALING_F, "points": SCALING_F, "solve_s": t_s,
                     "window_s": t_w, "ratio": t_w / t_s, "us_per_point": 1e6 * t_w / SCALING_F, "recomputed": redo,
                     "peak_bytes": _peak(lambda s=system: _window([s], omega))})
    out = {"rows": rows, "exponent": None, "exponent_top": None, "dense": None}
    if len(rows) >= 2:
        ln, lt = np.log([r["n"] for r in rows]), np.log([r["window_s"] for r in rows])
        out["exponent"] = float(np.polyfit(ln, lt, 1)[0])
        out["exponent_top"] = float((lt[-1] - lt[-2]) / (ln[-1] - ln[-2]))
    if dense and rows:
        system = chain(rows[-1]["n"])
        t0 = time.perf_counter()
        _dense_window(system, omega)
        t_d = time.perf_counter() - t0
        t0 = time.perf_counter()
        _window([system], omega)
        t_w = time.perf_counter() - t0
        out["dense"] = {"n": rows[-1]["n"], "dense_s": t_d, "window_s": t_w, "speedup": t_d / t_w,
                        "peak_bytes": _peak(lambda: _dense_window(system, omega))}
    return out


def run(*, quick: bool, sizes: dict | None = None) -> dict:
    """Time the window measure: paper models against F, chains against n, and n = 40.

    Parameters
    ----------
    quick : bool, keyword-only
        A smoke run (< 30 s): fewer sizes and repeats.
    sizes : dict, optional, keyword-only
        Overrides :data:`SIZES` (tests use :data:`TINY`).

    Returns
    -------
    dict
        ``paper`` and ``chains``: rows with times [s], ratio to the batched solve,
        µs per point, recomputed elements, peak memory [bytes]; ``scaling``: chains of
        n = 10, 20, 40 x 200 frequencies (``rows`` as above, ``exponent`` of time against n,
        ``exponent_top`` between the two largest, ``dense``: the dense-kernel path at n = 40
        in the same run, full mode only, or None); ``simulate`` (full mode only) or None;
        ``load_before``, ``load_after``, ``quick``, ``cpus``.
    """
    from .tools import repeats as repeat_count

    s = dict(sizes or SIZES["quick" if quick else "full"])
    load0 = _load()
    repeats = repeat_count(s["repeats"], quick=quick)
    paper = _paper()
    rows = [_case("5 paper models", paper, F, repeats, memory=F <= 2000) for F in s["paper_F"]]
    chains = []
    for n in s["chains"]:
        for F in ((200,) if quick else ((200, 2000) if n <= 12 else (200,))):
            chains.append(_case(f"chain n = {n}", [chain(n)], F, 1 if n >= 20 else repeats))
    scaling = _scaling(s.get("scaling", ()), repeats, dense=s.get("dense", False))
    sim = _simulate_n40() if s["simulate"] else None
    return {"paper": rows, "chains": chains, "scaling": scaling, "simulate": sim, "load_before": load0,
            "load_after": _load(), "quick": quick, "cpus": os.cpu_count(), "T": T_WINDOW}


def render(result: dict) -> str:
    """The markdown section of :func:`run`'s result.

    Examples
    --------
    >>> row = {"case": "x", "F": 2, "points": 2, "solve_s": 1e-3, "window_s": 2e-3, "ratio": 2.0,
    ...        "us_per_point": 1000.0, "recomputed": 0, "peak_bytes": 1e6}
    >>> text = render({"paper": [row], "chains": [row], "scaling": None, "simulate": None, "load_before": "1 1 1",
    ...                "load_after": "1 1 1", "quick": True, "cpus": 2, "T": 300.0})
    >>> text.splitlines()[0] == HEADING
    True
    """
    def table(rows):
        lines = ["| case | F | points | window [s] | batched solve [s] | ratio | µs/point | peak memory | recomputed |",
                 "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in rows:
            peak = f"{r['peak_bytes'] / 1e6:.0f} MB" if r.get("peak_bytes") is not None else "-"
            lines.append(f"| {r['case']} | {r['F']} | {r['points']} | {r['window_s']:.3g} | {r['solve_s']:.3g} | "
                         f"{r['ratio']:.1f}x | {r['us_per_point']:.3g} | {peak} | {r['recomputed']} |")
        return "\n".join(lines)

    out = [HEADING, "",
           f"`harmonic.engine.window.window_powers`, T = {result['T']:g} s from rest, frequencies 1 Hz to 1 kHz "
           "(log-spaced). Ratio: time of the window measure over a batched `np.linalg.solve` of the same "
           "systems in the same run (the steady displacements alone); medians of "
           f"{'1' if result['quick'] else '3'} repeats (1 for n >= 20). Peak memory: tracemalloc peak of one call. "
           f"Machine load (1/5/15 min) {result['load_before']} before, {result['load_after']} after, "
           f"{result['cpus']} CPUs{' (quick run)' if result['quick'] else ''}.", "",
           "### The five paper models against F", "", table(result["paper"]), "",
           "### Chains against n", "", table(result["chains"]), ""]
    sc = result.get("scaling")
    if sc and sc["rows"]:
        out += [f"### Scaling: chains x {sc['rows'][0]['F']} frequencies", "", table(sc["rows"]), ""]
        if sc["exponent"] is not None:
            sizes = ", ".join(str(r["n"]) for r in sc["rows"])
            out += [f"Time against n (n = {sizes}): exponent {sc['exponent']:.2f} (least squares), "
                    f"{sc['exponent_top']:.2f} between the two largest; the window and the solve alternate "
                    "within each repeat.", ""]
        d = sc.get("dense")
        if d:
            out += [f"Same run, n = {d['n']}: the dense P2^2 kernel (no low-rank factor) {d['dense_s']:.3g} s and "
                    f"{d['peak_bytes'] / 1e6:.0f} MB peak, the factored kernel {d['window_s']:.3g} s "
                    f"({d['speedup']:.1f}x faster).", ""]
    sim = result.get("simulate")
    if sim:
        out += ["### Against time stepping", "",
                f"A {sim['n']}-point chain at {sim['frequency']:g} Hz, T = {sim['T']:g} s from rest: `validation.simulate` "
                f"{sim['simulate_s']:.3g} s, the closed form {sim['window_s']:.3g} s including its once-per-model "
                f"preparation ({sim['speedup']:.1f}x faster; each further frequency costs the closed form about "
                "the per-point time of the table above); largest relative deviation of the RMS powers "
                f"{sim['max_rel_dev']:.1e} (the time stepping's tolerance).", ""]
    return "\n".join(out)


if __name__ == "__main__":  # pragma: no cover
    import sys

    print(render(run(quick="--quick" in sys.argv)))
