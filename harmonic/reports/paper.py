"""The paper reproduction report: ``reports/paper-reproduction.md`` and its figures.

:func:`reproduce` regenerates the whole report (``harmonic reproduce``);
:func:`tables` computes only its markdown tables (fast, no figures), so a test
can check that the committed report matches the code.

The numbers the paper prints are kept here as data, clearly labelled
(:data:`PAPER_TABLE4`, :data:`PAPER_TABLE5`, :data:`PAPER_RANGES`,
:data:`PAPER_ISO_SHARES`). They are only put beside ours, never used to
compute them. Our numbers come from :func:`harmonic.sweep`,
:func:`harmonic.compare` and :func:`harmonic.resonances`, for both measures:

- ``window``: RMS over [0, 300] s of the response from rest (the paper's protocol);
- ``steady``: RMS over one period of the steady-state response.

"Increase" in the paper's section 4 ranges is read as ``|IP - 100 %|`` (eq. 4.1),
the same convention as its Table 5 (``|IG - 100 %|``, eq. 4.8).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import xarray as xr

from .._version import __version__
from ..catalog import PAPER, REFERENCE
from ..compare import compare, resonances
from ..sweep import PAPER_FREQUENCIES, sweep

__all__ = ["reproduce", "main", "tables", "render", "PAPER_TABLE4", "PAPER_TABLE5", "PAPER_RANGES", "PAPER_ISO_SHARES",
           "WINDOW", "REPORT_NAME"]

#: The paper's window [s]: RMS over 300 s of a simulation started from rest.
WINDOW = 300.0

#: File name of the report inside the output directory.
REPORT_NAME = "paper-reproduction.md"

_DONG = PAPER[1:]
_ROMAN = {"dong2007-v1": "I", "dong2007-v2": "II", "dong2007-v3": "III", "dong2007-v4": "IV"}

# ----------------------------------------------------------------------------- the paper's printed numbers
#: THE PAPER'S Table 4: resonant frequency of subsystem j [Hz], j = 1..n (as printed).
PAPER_TABLE4 = {
    "iso10068-z": (51.33, 107.96, 4.73),
    "dong2007-v1": (8.37, 26.04, 223.7, 27.73),
    "dong2007-v2": (9.04, 36.44, 134.1, 19.94),
    "dong2007-v3": (8.79, 37.41, 178.2, 24.67),
    "dong2007-v4": (8.96, 34.38, 212.5, 28.70),
}

#: THE PAPER'S Table 5: relative error |IG - 100| [%] at 16, 30, 60, 90 Hz (as printed, in its row order).
PAPER_TABLE5 = {
    "dong2007-v2": (2.0, 47.0, 14.0, 2.0),
    "dong2007-v3": (22.0, 78.0, 31.0, 12.0),
    "dong2007-v1": (43.0, 101.0, 36.0, 16.0),
    "dong2007-v4": (40.0, 104.0, 45.0, 20.0),
}

#: THE PAPER'S ranges stated in the text of section 4: (what, quantity, variants, low, high) [%].
#: quantity: ("increase", kind) = |IP - 100| over the four frequencies; ("ig90",) = |IG - 100| at 90 Hz;
#: ("share", segment) = segment share (eq. 4.9) over the four frequencies.
PAPER_RANGES = (
    ("elasticity increase, V1 and V4", ("increase", "elasticity"), ("dong2007-v1", "dong2007-v4"), 66.0, 519.0),
    ("elasticity increase, V3", ("increase", "elasticity"), ("dong2007-v3",), 34.0, 373.0),
    ("elasticity increase, V2", ("increase", "elasticity"), ("dong2007-v2",), 1.0, 222.0),
    ("loss increase, V1-V4", ("increase", "loss"), _DONG, 12.0, 132.0),
    ("inertia increase, V1-V4", ("increase", "inertia"), _DONG, 0.03, 20.0),
    ("total increase IG − 100 at 90 Hz, V1-V4", ("ig90",), _DONG, 4.0, 21.0),
    ("Dong share, theoretical point z3 + z4", ("share", "hand-tool"), _DONG, 67.0, 99.0),
    ("Dong share, palm-wrist-forearm z2", ("share", "elbow-forearm-wrist"), _DONG, 1.0, 30.0),
    ("Dong share, upper arm-shoulder z1", ("share", "shoulder-arm"), _DONG, 0.02, 4.0),
)

#: THE PAPER'S ISO 10068 shares (Fig. 5, text of section 4) [%]: {frequency: {segment: (relation, value)}}.
#: At 90 Hz the paper writes "91 %", "over 5 %" and "less than 4 %".
PAPER_ISO_SHARES = {
    16.0: {"shoulder-arm": ("", 40.0), "elbow-forearm-wrist": ("", 34.0), "hand-tool": ("", 26.0)},
    90.0: {"hand-tool": ("", 91.0), "elbow-forearm-wrist": (">", 5.0), "shoulder-arm": ("<", 4.0)},
}

_SEGMENT_NAME = {"shoulder-arm": "z1 shoulder-arm", "elbow-forearm-wrist": "z2 forearm-elbow",
                 "hand-tool": "z3 hand-tool"}


# ----------------------------------------------------------------------------- computing
def _results(*, window: float = WINDOW) -> dict:
    """Our numbers for the tables: comparisons (window and steady) at the paper's frequencies, Table 4."""
    f = list(PAPER_FREQUENCIES)
    return {
        "window": compare(sweep("all", f, window=window)),
        "steady": compare(sweep("all", f)),
        "resonances": resonances("all"),
    }


def _fmt(x: float, digits: int = 1) -> str:
    if np.isnan(x):
        return "–"
    if abs(x) < 1 and digits < 2:
        return f"{x:.2f}"
    return f"{x:.{digits}f}"


def _md_table(header: list[str], rows: list[list[str]], align: str | None = None) -> str:
    align = align or "l" + "r" * (len(header) - 1)
    sep = ["---:" if a == "r" else ":---" for a in align]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(sep) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _table4(res) -> str:
    r = res["resonances"]
    rows = []
    for v in PAPER:
        paper = PAPER_TABLE4[v]
        ours = r.sel(variant=v).values
        cells = []
        for j in range(4):
            if j < len(paper):
                digits = 1 if paper[j] >= 100 and v != "iso10068-z" else 2
                cells.append(f"{paper[j]:.{digits}f} / {ours[j]:.{digits}f}")
            else:
                cells.append("–")
        rows.append([v, *cells])
    return _md_table(["model", "j = 1", "j = 2", "j = 3", "j = 4"], rows)


def _table5(res) -> str:
    rows = []
    for v, paper in PAPER_TABLE5.items():
        w = res["window"].relative_error.sel(variant=v).values
        s = res["steady"].relative_error.sel(variant=v).values
        rows.append([f"V{v[-1]} ({v})", "paper", *(f"{x:.0f}" for x in paper)])
        rows.append(["", "300 s window", *(_fmt(x) for x in w)])
        rows.append(["", "steady state", *(_fmt(x) for x in s)])
    return _md_table(["variant", "measure", *(f"{f:g} Hz" for f in PAPER_FREQUENCIES)], rows, align="llrrrr")


def _table5_gap(res) -> dict:
    """Largest |ours - paper| in Table 5 [percentage points] for each measure, and where (``<measure>_cell``)."""
    out = {}
    for m in ("window", "steady"):
        cells = [(float(abs(x - p)), v, f) for v, paper in PAPER_TABLE5.items()
                 for x, p, f in zip(res[m].relative_error.sel(variant=v).values, paper, PAPER_FREQUENCIES)]
        out[m], v, f = max(cells)
        out[f"{m}_cell"] = f"{v} at {f:g} Hz"
    return out


def _range(c: xr.Dataset, quantity: tuple, variants) -> tuple[float, float]:
    if quantity[0] == "increase":
        x = np.abs(c.ip.sel(kind=quantity[1], variant=list(variants)).values - 100.0)
    elif quantity[0] == "ig90":
        x = c.relative_error.sel(variant=list(variants), frequency=90.0).values
    else:
        x = c.segment_share.sel(segment=quantity[1], variant=list(variants)).values
    return float(np.nanmin(x)), float(np.nanmax(x))


def _rng(lo: float, hi: float) -> str:
    return f"{_fmt(lo)}–{_fmt(hi)}"


def _ranges(res) -> str:
    rows = []
    for what, quantity, variants, lo, hi in PAPER_RANGES:
        w = _range(res["window"], quantity, variants)
        s = _range(res["steady"], quantity, variants)
        paper = f"{lo:g}–{hi:g}"
        rows.append([what, paper, _rng(*w), _rng(*s)])
    return _md_table(["quantity (over 16, 30, 60, 90 Hz) [%]", "paper", "300 s window", "steady state"], rows,
                     align="lrrr")


def _iso_shares(res) -> str:
    rows = []
    for f, segs in PAPER_ISO_SHARES.items():
        for seg in ("shoulder-arm", "elbow-forearm-wrist", "hand-tool"):
            rel, value = segs[seg]
            w = float(res["window"].segment_share.sel(variant=REFERENCE, frequency=f, segment=seg))
            s = float(res["steady"].segment_share.sel(variant=REFERENCE, frequency=f, segment=seg))
            rows.append([f"{f:g} Hz", _SEGMENT_NAME[seg], f"{rel}{value:g}", _fmt(w), _fmt(s)])
    return _md_table(["frequency", "ISO 10068 point", "paper", "300 s window", "steady state"], rows,
                     align="llrrr")


def tables(*, window: float = WINDOW, results: dict | None = None) -> dict[str, str]:
    """The report's markdown tables, computed now.

    Returns
    -------
    dict of str
        ``table4``, ``table5``, ``ranges``, ``iso_shares``: markdown tables, paper vs ours.

    Examples
    --------
    >>> t = tables()
    >>> sorted(t)
    ['iso_shares', 'ranges', 'table4', 'table5']
    >>> print(t["table5"].splitlines()[2])
    | V2 (dong2007-v2) | paper | 2 | 47 | 14 | 2 |
    """
    res = results if results is not None else _results(window=window)
    return {"table4": _table4(res), "table5": _table5(res), "ranges": _ranges(res), "iso_shares": _iso_shares(res)}


# ----------------------------------------------------------------------------- figures
def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    from ..plot import pyplot

    pyplot().close(fig)
    return path


def _paper_fig5(frequency: float) -> dict | None:
    if frequency not in PAPER_ISO_SHARES:
        return None
    return {seg: {REFERENCE: value} for seg, (_, value) in PAPER_ISO_SHARES[frequency].items()}


def _figures(res: dict, dense: dict, figdir: Path) -> dict[str, Path]:
    """Draw the report's figures into ``figdir``; return {key: path}."""
    from ..plot import (mark_frequencies, plot_increase, plot_ig, plot_segment_shares, plot_shares, plot_spectrum,
                       plot_total, pyplot)

    plt = pyplot()
    out = {}
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), sharey=True)
    for ax, v in zip(axes.ravel(), _DONG):
        plot_increase(res["window"], v, ax=ax)
        ax.set_title(f"({'abcd'[_DONG.index(v)]}) variant {_ROMAN[v]} ({v})")
    fig.suptitle("Fig. 3 redrawn: increase of each kind of power over ISO 10068, IP - 100 % (eq. 4.1), "
                 "300 s from rest")
    out["fig3"] = _save(fig, figdir / "fig3-increase-per-kind.png")

    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), sharey=True)
    paper = {v: list(p) for v, p in PAPER_TABLE5.items()}
    plot_ig(res["window"], ax=axes[0], paper=paper)
    plot_ig(res["steady"], ax=axes[1], paper=paper)
    axes[0].set_title("300 s from rest (the paper's measure)")
    axes[1].set_title("steady state")
    fig.suptitle("Fig. 4 redrawn: total power increase over ISO 10068, IG - 100 % (eq. 4.8); "
                 "diamonds: the paper's Table 5")
    out["fig4"] = _save(fig, figdir / "fig4-total-increase.png")

    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), sharey=True)
    for ax, f in zip(axes.ravel(), PAPER_FREQUENCIES):
        plot_segment_shares(res["window"], f, ax=ax, paper=_paper_fig5(f))
        ax.set_title(f"({'abcd'[PAPER_FREQUENCIES.index(f)]}) f = {f:g} Hz")
    fig.suptitle("Fig. 5 redrawn: share of the total power per body segment (eq. 4.9; Dong z3 + z4 summed), "
                 "300 s from rest; diamonds: the paper's ISO values")
    out["fig5"] = _save(fig, figdir / "fig5-segment-shares.png")

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(10, 9), sharex=True, height_ratios=(3, 2))
    plot_total(dense["steady"], ax=ax, label_suffix=" steady")
    plot_total(dense["window"], ax=ax, linestyle="--", label_suffix=" 300 s window")
    ax.set_title("Total RMS power, 1 Hz - 1 kHz: steady state (solid) and 300 s from rest (dashed)")
    ax.set_xlabel("")
    f = dense["steady"].frequency.values
    for i, v in enumerate(dense["steady"].variant.values):
        gap = 100.0 * (dense["window"].total.sel(variant=v).values / dense["steady"].total.sel(variant=v).values
                       - 1.0)
        ax2.plot(f, gap, color=f"C{i}", label=str(v))
    ax2.set_xscale("log")
    ax2.set_xlim(f.min(), f.max())
    ax2.set_ylabel("300 s window / steady - 1 [%]")
    ax2.set_xlabel("Excitation frequency f [Hz]")
    ax2.set_title("What the start-up transient adds to the total RMS power over 300 s")
    ax2.grid(True, which="major", alpha=0.4)
    for a in (ax, ax2):
        mark_frequencies(a, PAPER_FREQUENCIES, label="the paper's frequencies (16, 30, 60, 90 Hz)")
    ax.legend(fontsize="small", ncol=2)
    ax2.legend(fontsize="small")
    out["dense_total"] = _save(fig, figdir / "dense-total.png")

    fig, axes = plt.subplots(1, 3, figsize=(17, 5), sharey=True)
    for ax, kind in zip(axes, ("inertia", "loss", "elasticity")):
        plot_spectrum(dense["steady"], kind, ax=ax)
        ax.set_title(f"{kind}, sum over the points (steady)")
    fig.suptitle("RMS power of each kind per variant, 1 Hz - 1 kHz, steady state")
    out["dense_kinds"] = _save(fig, figdir / "dense-kinds.png")

    fig, axes = plt.subplots(3, 2, figsize=(15, 12))
    for ax, v in zip(axes.ravel(), PAPER):
        plot_shares(dense["steady"], v, ax=ax)
    axes.ravel()[-1].set_visible(False)
    fig.suptitle("Share of each point in the total power (eq. 4.9) vs frequency, steady state")
    out["dense_shares"] = _save(fig, figdir / "dense-shares.png")
    return out


# ----------------------------------------------------------------------------- the document
def _peaks(dense: xr.Dataset) -> str:
    parts = []
    for v in dense.variant.values:
        t = dense.total.sel(variant=v).values
        i = int(np.nanargmax(t))
        parts.append(f"{v} {float(dense.frequency[i]):.2g} Hz")
    return ", ".join(parts)


def _facts(res: dict, dense: dict) -> dict:
    """Numbers quoted in the text of the report."""
    w = res["window"]
    iso90 = {m: {seg: float(res[m].segment_share.sel(variant=REFERENCE, frequency=90.0, segment=seg))
                 for seg in ("shoulder-arm", "elbow-forearm-wrist", "hand-tool")} for m in ("window", "steady")}
    return {"gaps": _table5_gap(res), "peaks": _peaks(dense["steady"]), "iso90": iso90,
            "dense_points": int(dense["steady"].frequency.size),
            "inertia_lo": _range(w, ("increase", "inertia"), _DONG)[0], **_iso_gap(dense)}


def _iso_gap(dense: dict) -> dict:
    """Largest relative excess [%] of the window total over the steady total for the reference, and where."""
    gap = 100.0 * (dense["window"].total.sel(variant=REFERENCE) / dense["steady"].total.sel(variant=REFERENCE) - 1)
    i = int(np.argmax(gap.values))
    return {"iso_gap": float(gap.values[i]), "iso_gap_f": float(dense["steady"].frequency.values[i])}


def _transient(window: float) -> str:
    """One sentence: how much the transient adds to the elasticity power at a far point (Dong V1, z1, 90 Hz)."""
    w = sweep("dong2007-v1", [90.0], window=window).elasticity.sel(point=1).item()
    s = sweep("dong2007-v1", [90.0]).elasticity.sel(point=1).item()
    return (f"at 90 Hz the RMS power of elasticity at Dong V1's upper arm-shoulder (z1) is {w:.3g} W over "
            f"{window:g} s from rest but {s:.3g} W in steady state, {w / s:.0f} times less")


def render(tab: dict[str, str], figures: dict[str, str], *, gaps: dict, dense_points: int,
           peaks: str, iso90: dict, inertia_lo: float, iso_gap: float, iso_gap_f: float,
           transient: str) -> str:
    """The markdown of the report from its tables, figure paths (relative to the report) and a few numbers.

    ``figures`` maps ``fig3``, ``fig4``, ``fig5``, ``dense_total``, ``dense_kinds``,
    ``dense_shares`` to paths; the keyword numbers are those quoted in the text
    (see ``_facts``). Used by :func:`reproduce`.
    """
    fig = lambda key, alt: f"![{alt}]({figures[key]})"  # noqa: E731
    return f"""# Reproduction of Dobry & Hermann (2015) with `harmonic`

*Generated by `harmonic reproduce` (harmonic {__version__}); do not edit by hand. The paper's printed numbers
are kept as data in `harmonic/reports/paper.py` and only put beside ours; ours come from `harmonic.sweep`,
`harmonic.compare` and `harmonic.resonances`.*

The paper compares the ISO 10068:1998 hand-arm model (z direction, three points) with the four variants of
Dong et al. (2007) (four points) under a sine force of 200 N on the hand-tool point, with a 6 kg tool, at
16, 30, 60 and 90 Hz. It obtained the RMS powers of inertia, loss and elasticity at each point by integrating
the equations of motion for 300 s from rest. We give every number two ways, in closed form:

- **300 s window**: RMS over [0, 300] s of the response started at rest: the paper's protocol;
- **steady state**: RMS over one period of the periodic response: what the system does once started.

## Table 4: resonant frequencies of the subsystems

`sqrt(K_jj / M_jj) / 2π` [Hz], the tool mass in `M_jj` of the drive point. Each cell: paper / ours.

{tab["table4"]}

## Table 5: relative error |IG − 100 %| in total power (eq. 4.8)

All values in %. The paper's rows are in its order.

{tab["table5"]}

The 300 s window reproduces every cell of Table 5 within {gaps["window"]:.2f} percentage points (the largest
gap: {gaps.get("window_cell", "see the table")}; the paper prints whole percent). The steady state differs by up to {gaps["steady"]:.1f} points: the paper's numbers
contain the start-up transient.

## Fig. 3, 4 and 5 redrawn from our numbers

Fig. 3: the increase of each kind of power of the Dong variants over ISO 10068, `IP − 100 %` (eq. 4.1),
300 s from rest. The paper prints no values for this figure; its stated ranges are compared below.

{fig("fig3", "Fig. 3 redrawn")}

Fig. 4: the increase of the total power, `IG − 100 %` (eq. 4.8); left the 300 s window, right the steady
state. The diamonds are the paper's Table 5 (`|IG − 100|`).

{fig("fig4", "Fig. 4 redrawn")}

Fig. 5: the share of the total power on each body segment (eq. 4.9); for Dong's model z3 + z4 are summed
into the paper's "theoretical point" (hand-tool). The diamonds are the ISO values the paper's text gives at
16 Hz and 90 Hz (at 90 Hz it writes "91 %", "over 5 %" and "less than 4 %").

{fig("fig5", "Fig. 5 redrawn")}

## The ranges stated in section 4 of the paper

"Increase" is `|IP − 100 %|` per kind (eq. 4.1) over the four frequencies and the variants named, the same
convention as Table 5. Shares are eq. 4.9 per body segment.

{tab["ranges"]}

The ISO 10068 shares per point (Fig. 5):

{tab["iso_shares"]}

## Dense sweeps to 1 kHz

What the paper could not afford with 300 s simulations: {dense_points} log-spaced frequencies from 1 Hz
to 1 kHz for each of the five models, in both measures (a few seconds in all). On the ISO 10068 panels
the dashed lines mark its validity range (10–500 Hz); the dotted, labelled lines are the paper's four
frequencies. Every model has one peak of total power, below 10 Hz ({peaks}, steady state), at its
lowest, lightly damped mode; above about 10 Hz the total power falls steadily with frequency. The lower
panel of the first figure shows what the start-up transient adds to the total over 300 s: most for the
reference model, ISO 10068 ({iso_gap:.0f} % at {iso_gap_f:.0f} Hz), less for Dong's variants, which is why
IG, and so Table 5, is smaller in the window than in steady state.

{fig("dense_total", "Total power 1 Hz - 1 kHz")}

{fig("dense_kinds", "Each kind of power 1 Hz - 1 kHz")}

{fig("dense_shares", "Shares vs frequency")}

## Discussion

**What reproduces.** Table 4 to every printed digit: it depends only on the parameters of Tables 2 and 3.
Table 5 within {gaps["window"]:.2f} percentage points, and only with the paper's own measure, the RMS over
300 s from rest. The shares of ISO 10068 at 16 Hz (40 / 34 / 26 %) within 1 point, the ranges of the segment shares
in Dong's model and of the increase in loss to the paper's rounding, and the range of the increase in
inertia except its lower end ({inertia_lo:.2f} % here, 0.03 % in the paper).

**What does not, and why.**

- *Steady state vs the 300 s window.* A run from rest carries a start-up transient: the free vibration of
  the model's own modes, excited because the motion starts from zero. It decays within seconds, but its
  energy is finite, so it does not disappear from an RMS taken over a finite window: it only shrinks like
  1/T. It weighs most in the power of elasticity at the points far from the tool, where `K_jj` is large and
  the forced motion is tiny at the higher frequencies: {transient}. This is why the steady-state values
  differ from the paper's, up to {gaps["steady"]:.0f} points in Table 5 and much more in the elasticity
  ranges, and why the paper's numbers depend on its choice of 300 s. The steady state is the property of the
  model; the window is the property of the paper's experiment.
- *Elasticity increase of the Dong variants.* Our ranges do not match the paper's 66–519 %, 34–373 % and
  1–222 %: the lower ends agree roughly, but the window gives upper ends about half the paper's and the
  steady state far higher ones. The elasticity terms are the ones the transient dominates, so they are the
  most sensitive to how it was integrated. Solver tolerance does not explain it: the time-domain
  cross-check (`reports/validation.md`) integrates all 20 cases with the paper's settings (an Adams-type
  solver, rtol 1e-3, steps 1e-4 to 1e-3 s) and moves a single point's power by at most 3.8 % and a case's
  total by at most 0.33 %, far from the factor of about two between the paper's upper ends and ours. Since
  the same runs give Table 5 within {gaps["window"]:.2f} points, the sums of all three kinds agree with the paper while its
  stated elasticity ranges do not; we cannot tell from the paper how those ranges were read off (Fig. 3 is
  only a picture), so we report both measures and tune nothing to the paper.
- *ISO 10068 at 90 Hz.* The paper gives 91 % / over 5 % / under 4 % for hand-tool / forearm-elbow /
  arm-shoulder. The window gives {iso90["window"]["hand-tool"]:.1f} / {iso90["window"]["elbow-forearm-wrist"]:.1f} /
  {iso90["window"]["shoulder-arm"]:.1f} %, the steady state {iso90["steady"]["hand-tool"]:.1f} /
  {iso90["steady"]["elbow-forearm-wrist"]:.1f} / {iso90["steady"]["shoulder-arm"]:.1f} %: the paper's numbers
  lie between the two, the same transient at work at the ISO model's far points.
- *Total power at 90 Hz.* The paper's text says "4 % to 21 %", close to but not the same as its own
  Table 5 (2 % to 20 % at 90 Hz); ours follows Table 5.

The time-domain cross-check (`harmonic validate`, `reports/validation.md`) integrates the same equations
numerically and agrees with these closed forms to 4e-10 in every case.
"""


def reproduce(out: str | os.PathLike = "reports", *, window: float = WINDOW, dense_points: int = 500,
              progress: Callable[[str], None] | None = None) -> Path:
    """Regenerate the paper reproduction report: ``out/paper-reproduction.md`` and ``out/figures/*.png``.

    Parameters
    ----------
    out : path-like
        Output directory (created if needed).
    window : float, keyword-only
        The paper's window [s] (300).
    dense_points : int, keyword-only
        Number of log-spaced frequencies of the dense sweeps, 1 Hz to 1 kHz.
    progress : callable, optional, keyword-only
        Called with a short text before each step.

    Returns
    -------
    pathlib.Path
        The markdown file written.

    Examples
    --------
    >>> reproduce("reports")  # doctest: +SKIP
    PosixPath('reports/paper-reproduction.md')
    """
    say = progress or (lambda text: None)
    out = Path(out)
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    say("computing Tables 4 and 5 (300 s window and steady state)")
    res = _results(window=window)
    tab = tables(results=res)
    say(f"dense sweeps, {dense_points} frequencies 1 Hz - 1 kHz, both measures")
    f = np.geomspace(1.0, 1000.0, dense_points)
    dense = {"steady": sweep("all", f), "window": sweep("all", f, window=window)}
    say(f"drawing figures in {figdir}")
    paths = _figures(res, dense, figdir)
    rel = {k: p.relative_to(out).as_posix() for k, p in paths.items()}
    text = render(tab, rel, **_facts(res, dense), transient=_transient(window))
    target = out / REPORT_NAME
    tmp = target.with_suffix(".md.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, target)
    return target


def main(argv: list[str] | None = None) -> int:
    """``python -m harmonic.reports.paper [--out DIR]``: regenerate the report, as ``harmonic reproduce`` does."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m harmonic.reports.paper", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="reports", metavar="DIR",
                   help="directory of paper-reproduction.md; figures go to DIR/figures (default: reports)")
    args = p.parse_args(argv)
    print(f"wrote {reproduce(args.out, progress=lambda text: print(text, flush=True))}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    import sys

    sys.exit(main())
