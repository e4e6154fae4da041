"""The validation report: ``reports/validation.md`` and its figure of a start-up transient.

:func:`tables` renders the markdown tables of a :class:`validation.crosscheck.CrossCheck`
(also printed by the command line); :func:`write_report` writes the report and
:func:`figure_transient` the figure (matplotlib is imported there only).
"""

from __future__ import annotations

import datetime
import os
import platform
from pathlib import Path

import numpy as np
import xarray as xr

from harmonic import __version__

from .crosscheck import ALL_KINDS, CrossCheck

__all__ = ["tables", "write_report", "figure_transient", "REPORT_NAME", "FIGURE_NAME"]

#: File names inside the output directory.
REPORT_NAME = "validation.md"
FIGURE_NAME = "validation-transient.png"

_SHORT = {"inertia": "I", "loss": "L", "elasticity": "E", "total": "total"}


def _sci(x: float) -> str:
    return "–" if not np.isfinite(x) else ("0" if x == 0 else f"{x:.1e}")


def _md(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join([":---"] + ["---:"] * (len(header) - 1)) + "|"]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def _cases(ds: xr.Dataset):
    return [(str(v), float(f)) for v in ds.variant.values for f in ds.frequency.values]


def _kind_columns(d: xr.DataArray, v: str, f: float, fmt=_sci) -> list[str]:
    return [fmt(float(d.sel(kind=k, variant=v, frequency=f))) for k in ALL_KINDS]


def table_differences(check: CrossCheck, settings: str) -> str:
    """Per case and kind: max over points of |numeric / closed - 1|, window and steady."""
    d = check.differences
    head = ["case"] + [f"window {_SHORT[k]}" for k in ALL_KINDS] + [f"steady {_SHORT[k]}" for k in ALL_KINDS]
    rows = []
    for v, f in _cases(d):
        rows.append([f"{v} {f:g} Hz"] + _kind_columns(d.window_max.sel(settings=settings), v, f)
                    + _kind_columns(d.steady_max.sel(settings=settings), v, f))
    return _md(head, rows)


def table_solver_vs_transient(check: CrossCheck, settings: str) -> str:
    """Per case and kind [%]: the solver's error (numeric vs exact window) beside the start-up transient."""
    d = check.differences

    def pct(x):
        return "–" if not np.isfinite(x) else f"{100 * x:.3g}"

    head = (["case"] + [f"solver {_SHORT[k]} [%]" for k in ALL_KINDS] + ["solver / total [%]"]
            + [f"transient {_SHORT[k]} [%]" for k in ALL_KINDS] + ["transient / total [%]"])
    rows = [[f"{v} {f:g} Hz"] + _kind_columns(d.window_max.sel(settings=settings), v, f, pct)
            + [pct(float(d.window_share.sel(settings=settings, variant=v, frequency=f)))]
            + _kind_columns(d.transient_max, v, f, pct)
            + [pct(float(d.transient_share.sel(variant=v, frequency=f)))] for v, f in _cases(d)]
    return _md(head, rows)


def table_table5(check: CrossCheck) -> str | None:
    """``|IG - 100|`` [%] (Table 5) from the exact window, the simulations and the steady state."""
    if "table5" not in check.differences:
        return None
    t5 = check.differences.table5
    sources = list(t5.source.values)
    head = ["variant", "f [Hz]"] + [f"{s}" for s in sources]
    rows = []
    for v, f in _cases(t5):
        if v == str(t5.attrs.get("reference", "iso10068-z")) or np.allclose(t5.sel(variant=v).values, 0):
            continue
        rows.append([v, f"{f:g}"] + [f"{float(t5.sel(source=s, variant=v, frequency=f)):.2f}" for s in sources])
    return _md(head, rows)


def table_timing(check: CrossCheck) -> str:
    """Solver, batches, steps, right-hand-side calls and wall time per settings."""
    head = ["settings", "method", "ODE systems", "cases", "state size", "steps", "RHS calls", "wall time [s]",
            "per case [s]"]
    rows = []
    for name, ds in check.numeric.items():
        batches, cases = int(ds.attrs["batches"]), int(ds.attrs["cases"])
        points = int(np.isfinite(ds.inertia).sum())
        if batches == 1:
            steps, nfev, size = int(ds.steps.max()), int(ds.nfev.max()), f"{5 * points}"
        else:
            steps, nfev = int(ds.steps.sum()), int(ds.nfev.sum())
            per = [5 * int(np.isfinite(ds.inertia.isel(variant=i)).sum() // ds.frequency.size)
                   for i in range(ds.variant.size)]
            size = f"{min(per)}-{max(per)}" if min(per) != max(per) else f"{per[0]}"
        wall = float(ds.attrs["wall_time"])
        rows.append([name, str(ds.attrs["solver_method"]), str(batches), str(cases), size, f"{steps:,}",
                     f"{nfev:,}", f"{wall:.1f}", f"{wall / cases:.2f}"])
    return _md(head, rows)


def table_settings(check: CrossCheck) -> str:
    head = ["settings", "method", "rtol", "atol (x amplitude)", "max step [s]", "min step [s]", "cases per ODE"]
    rows = []
    for name, ds in check.numeric.items():
        a = ds.attrs
        rows.append([name, str(a["solver_method"]), f"{a['solver_rtol']:g}", f"{a['solver_atol']:g}",
                     f"{a['solver_max_step']:g}", f"{a['solver_min_step']:g}",
                     "all (one batched state)" if a["solver_batch"] else "1 (each case alone)"])
    return _md(head, rows)


def tables(check: CrossCheck) -> dict[str, str]:
    """The report's tables as markdown, by name."""
    out = {"settings": table_settings(check), "timing": table_timing(check)}
    for name in check.numeric:
        out[f"differences-{name}"] = table_differences(check, name)
        if name != "tight":
            out[f"solver-{name}"] = table_solver_vs_transient(check, name)
    t5 = table_table5(check)
    if t5 is not None:
        out["table5"] = t5
    return out


def summary(check: CrossCheck) -> list[str]:
    """One line per settings and comparison: the largest difference and the verdict."""
    lines = []
    for name in check.numeric:
        for comparison in ("window", "steady"):
            worst = check.worst(name, comparison)
            tol = check.tolerances[comparison] if name in check.checked else None
            verdict = "" if tol is None else (f" (tolerance {tol:g}: {'pass' if worst <= tol else 'FAIL'})")
            what = (f"numeric vs closed window [0, {check.duration:g}] s" if comparison == "window"
                    else "numeric late window vs closed steady state")
            share = float(check.differences[f"{comparison}_share"].sel(settings=name).max())
            lines.append(f"{name}: max |relative difference|, {what}: {worst:.2e}{verdict}; "
                         f"largest change of a point's power relative to its case total: {share:.2e}")
    return lines


# ----------------------------------------------------------------------------- figure
def figure_transient(check: CrossCheck, path: str | os.PathLike, *, case: tuple[str, float, int] | None = None,
                     settings: str | None = None) -> Path:
    """Elastic power of one point vs time from rest, with the steady level marked.

    Left: the instantaneous power ``K_jj z_j z'_j`` over the first seconds and the
    steady-state envelope ``+-sqrt(2) RMS`` (closed form); middle: the same over the
    last periods of the run, where it has settled on that envelope. Right: the running RMS
    over ``[0, t]`` (numeric) tending to the steady RMS, and the closed-form
    window value at T. Needs a simulation with ``series``.
    """
    from harmonic.plot import pyplot

    plt = pyplot()
    settings = settings or next(iter(check.numeric))
    ds = check.numeric[settings]
    if "time" not in ds.dims:
        raise ValueError("figure_transient needs a simulation with series=True")
    v, f, p = case or check.figure_case(settings)
    sel = {"variant": v, "frequency": f, "point": p}
    t = ds.time.values
    inst = ds.elasticity_t.sel(**sel).values
    running = ds.elasticity_rms_t.sel(**sel).values
    level = float(check.steady.elasticity.sel(**sel))
    win = float(check.window.elasticity.sel(**sel))
    name = str(ds.point_name.sel(variant=v, point=p).values)
    fig, (a, c, b) = plt.subplots(1, 3, figsize=(14, 4.2), gridspec_kw={"width_ratios": [3, 1.4, 3]})
    early = t <= min(3.0, t[-1])
    late = t >= t[-1] - min(10.0 / f, 0.5 * t[-1])
    for ax, part, title in ((a, early, f"{v}, {f:g} Hz, point {p} ({name}): start from rest"),
                            (c, late, "end of the run")):
        ax.plot(t[part], inst[part], lw=0.6, color="C0", label="numeric (from rest)")
        for sign in (1, -1):
            ax.axhline(sign * np.sqrt(2) * level, color="C3", ls="--", lw=1,
                       label="steady amplitude (closed form)" if sign > 0 else None)
        ax.set_xlabel("time t [s]")
        ax.set_title(title, fontsize=9)
    a.set_ylabel("elastic power $K_{jj} z_j \\dot z_j$ [W]")
    a.legend(fontsize=8, loc="upper right")
    c.set_ylim(-2.0 * level, 2.0 * level)
    pos = t > 0
    b.loglog(t[pos], running[pos], color="C0", label="running RMS over [0, t] (numeric)")
    b.axhline(level, color="C3", ls="--", label=f"steady RMS (closed form) {level:.3g} W")
    b.plot([check.duration], [win], "ks", label=f"window [0, {check.duration:g}] s (closed form) {win:.3g} W")
    b.set_ylim(bottom=min(level, win) / 30.0)
    b.set_xlim(left=max(t[pos][0], 1e-2 * check.duration / 300.0))
    b.set_xlabel("time t [s]")
    b.set_ylabel("RMS elastic power over [0, t] [W]")
    b.set_title("start-up transient: the RMS from rest approaches the steady level", fontsize=10)
    b.legend(fontsize=8)
    b.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- the report
def _table5_reading(check: CrossCheck) -> list[str]:
    """What the Table 5 columns say: solver error vs start-up transient, in percentage points."""
    t5 = check.differences.table5
    exact = t5.sel(source="window (closed)")
    transient = float(abs(exact - t5.sel(source="steady (closed)")).max())
    lines = []
    for name in check.numeric:
        moved = abs(t5.sel(source=f"window ({name})") - exact)
        v, f = np.unravel_index(int(moved.values.argmax()), moved.shape)
        lines.append(f"- {name} settings move |IG - 100 %| by at most {float(moved.max()):.2g} percentage points "
                     f"({t5.variant.values[v]} at {t5.frequency.values[f]:g} Hz);")
    lines.append(f"- the start-up transient (window {check.duration:g} s from rest vs steady state) moves it by "
                 f"up to {transient:.3g} percentage points.")
    return ["Reading Table 5 (below):", "", *lines]


def _render(check: CrossCheck, tab: dict[str, str], figure: str | None, command: str) -> str:
    names = list(check.numeric)
    first = check.numeric[names[0]]
    cases = int(first.attrs["cases"])
    verdict = "PASS" if check.passed else "FAIL"
    out = [
        "# Time-domain validation of the closed forms",
        "",
        f"Generated by `{command}` on {datetime.date.today().isoformat()} with harmonic {__version__}, "
        f"Python {platform.python_version()}, {os.cpu_count()} CPU cores. Regenerate with `harmonic validate` "
        "(or `python -m validation`).",
        "",
        "The paper integrated the equations of motion for 300 s from rest (MATLAB/Simulink, ode113) and took the "
        "RMS of the power products. `validation` does the same with scipy, independently of harmonic's closed "
        "forms: only the model matrices come from `harmonic.load(...).matrices()`. The state is augmented by one "
        "quadrature state per point and kind of power, q' = p(t)^2, so the solver integrates the mean squares at "
        "its own tolerance (see `validation/simulate.py`). The closed forms (`harmonic.sweep`) are used only to "
        "compare.",
        "",
        f"Cases: {cases} ({', '.join(map(str, first.variant.values))} at "
        f"{', '.join(f'{f:g}' for f in first.frequency.values)} Hz), window T = {check.duration:g} s, "
        f"F0 = {first.attrs['force_amplitude']:g} N, tool mass {first.attrs['tool_mass']:g} kg.",
        "",
        f"## Result: {verdict}",
        "",
        *[f"- {line}" for line in summary(check)],
        f"- start-up transient (closed window vs closed steady state), max over cases/points: "
        f"{100 * float(check.differences.transient_max.max()):.3g} % (elasticity), "
        f"{100 * float(check.differences.transient_max.sel(kind='total').max()):.3g} % (total)",
    ]
    if check.failures():
        out += ["", "Failures:", "", *[f"- {line}" for line in check.failures()]]
    out += [
        "",
        "The late window is the last whole number of periods after t_settle = 30 / sigma (sigma: the slowest "
        "free mode's decay rate, so exp(-sigma t) < 1e-13), rounded up to 0.1 s.",
        "",
        "## Solver settings",
        "",
        tab["settings"],
        "",
        "Tight: the 8th-order Dormand-Prince pair at rtol = atol = 1e-10 on a state scaled so that each point's "
        "steady amplitude is 1 (atol is relative to it); ten times looser or tighter (rtol 1e-9 or 1e-11) moves "
        "the RMS powers by less than 5e-9 (measured on the 20 cases over 20 s), far below the tolerances. "
        "Paper: an Adams method with the paper's tolerance 1e-3 and its step limits, each case in its own ODE "
        "as in the paper.",
    ]
    for name in names:
        out += ["", f"## Numeric ({name}) vs closed form, per case and kind", "",
                "Max over the points of |numeric / closed - 1|: window = RMS over [0, T] from rest vs "
                "`harmonic.sweep(window=T)`; steady = the simulation's late window vs "
                "`harmonic.sweep(window=None)`. I, L, E: inertia, loss, elasticity.", "",
                tab[f"differences-{name}"]]
    for name in names:
        if name == "tight":
            continue
        out += ["", f"## How far the {name} solver settings move the numbers, beside the start-up transient", "",
                f"solver: max over points of |numeric ({name}) / exact window - 1| [%]; transient: "
                "|exact window / steady - 1| [%], the effect of starting from rest and averaging over T. "
                "'/ total': the largest absolute change of one point's power as a share of the case's total "
                "power (large relative changes of a negligible power, e.g. a far point's elasticity, stay small "
                "there).", "",
                tab[f"solver-{name}"]]
    if "table5" in tab:
        out += ["", *_table5_reading(check)]
        out += ["", "## Table 5 (|IG - 100 %|, eq. 4.8) from each source", "",
                "IG from the closed-form window (what the paper's protocol gives exactly), from each simulation, "
                "and from the steady state. The difference between the first and the simulation columns is the "
                "solver error; the difference between window and steady is the start-up transient.", "",
                tab["table5"]]
    out += ["", "## Timing", "", tab["timing"], "",
            f"Whole cross-check (simulations, closed forms, comparisons): {check.elapsed:.1f} s. Each ODE "
            "system carries its cases in one state vector (block-diagonal operator), so the step count is set by "
            "the hardest case; the per-case cost is the system's time divided by its cases."]
    if figure:
        v, f, p = check.figure_case()
        out += ["", "## Start-up transient", "", f"![start-up transient]({figure})", "",
                f"{v} at {f:g} Hz, point {p}: the case and point where starting from rest raises the elastic RMS "
                "power most. Left: instantaneous elastic power from rest and the steady-state amplitude; middle: the "
                "last periods of the run, settled on the steady amplitude. Right: "
                f"the RMS over [0, t]; the free transient's energy is finite, so its share falls as 1/t but "
                f"is still large at T = {check.duration:g} s."]
    return "\n".join(out) + "\n"


def write_report(check: CrossCheck, out: str | os.PathLike = "reports", *, figure: bool = True,
                 command: str = "harmonic validate") -> list[Path]:
    """Write ``validation.md`` (and the figure, with ``figure``) into ``out``; return the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    fig_name = None
    first = next(iter(check.numeric.values()))
    if figure and "time" in first.dims:
        paths.append(figure_transient(check, out / FIGURE_NAME))
        fig_name = FIGURE_NAME
    report = out / REPORT_NAME
    tmp = report.with_suffix(".md.tmp")
    tmp.write_text(_render(check, tables(check), fig_name, command))
    tmp.replace(report)
    return [report, *paths]
