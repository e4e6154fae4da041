"""The biodynamics report: ``reports/biodynamics.md`` and its figures.

``python -m harmonic.reports.biodynamics [--out reports]`` regenerates it:

- the paper's five systems and ISO 10068 x and y compared by the driving-point
  impedance (modulus and phase) and the apparent mass at the one-third-octave
  centres 10-500 Hz (the ISO 10068 range), tool mass 0 (the ISO measurement);
- the distribution of the absorbed power (time-mean power of the dampers,
  :func:`harmonic.responses.responses`) over the body segments at 16, 30, 60 and
  90 Hz and over 10-500 Hz, side by side with the paper's diagonal shares
  (eq. 4.9, :func:`harmonic.compare`, steady state), the paper's set-up (200 N,
  6 kg tool);
- which variant is closest to ISO 10068 z (the paper's reference) by each measure,
  and where the bookkeeping share and the absorbed share disagree;
- the time-domain cross-check of the input and absorbed powers
  (:func:`validation.biodynamics.flows_crosscheck`, :data:`validation.biodynamics.FULL`).

:func:`tables` computes the markdown of everything but the cross-check and the
figures (fast), so a test can check that the committed report matches the code.

Band measures over 10-500 Hz: a segment's power integrated over ``ln f`` (the
trapezoid rule on :data:`BAND_POINTS` log-spaced frequencies) over the total
integrated the same way; the same for the diagonal powers. Distance of two
impedance curves: the RMS over the third-octave centres of ``20 log10(|Z_v| / |Z_ref|)``
[dB] and of the phase difference [deg]. The apparent mass is ``Z / (i w)``, so its
modulus ratio and phase difference are those of the impedance: it ranks the
variants the same way (shown, not counted twice).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from .._version import __version__
from ..catalog import PAPER, REFERENCE
from ..quantities import THIRD_OCTAVES
from ..model import SEGMENTS
from ..sweep import PAPER_FREQUENCIES

__all__ = ["tables", "build_report", "main", "VARIANTS", "BAND", "BAND_POINTS", "REPORT_NAME", "DISAGREE"]

#: The paper's five systems and the other two ISO 10068 directions.
VARIANTS = (*PAPER, "iso10068-x", "iso10068-y")

#: The ISO 10068 frequency range [Hz].
BAND = (10.0, 500.0)

#: Log-spaced frequencies of the band integrals.
BAND_POINTS = 400

#: File name of the report.
REPORT_NAME = "biodynamics.md"

#: Percentage points from which a bookkeeping share and an absorbed share are said to disagree.
DISAGREE = 10.0

_SHORT = {"shoulder-arm": "shoulder-arm", "elbow-forearm-wrist": "elbow-forearm-wrist", "hand-tool": "hand-tool"}


def _band_grid() -> np.ndarray:
    return np.geomspace(*BAND, BAND_POINTS)


def _integral_ln_f(y: xr.DataArray) -> xr.DataArray:
    """The trapezoid integral over ln f of y (..., frequency)."""
    return y.assign_coords(lnf=("frequency", np.log(y.frequency.values))).swap_dims(frequency="lnf") \
        .integrate("lnf")


def compute() -> dict:
    """All the numbers of the report (Datasets), no figures, no time-domain run."""
    from ..compare import compare
    from ..responses import responses
    from ..sweep import sweep

    iso = responses(VARIANTS, THIRD_OCTAVES, tool_mass=0.0)
    points = responses(VARIANTS, PAPER_FREQUENCIES)                     # 200 N, 6 kg tool
    band = responses(VARIANTS, _band_grid())
    diag_points = compare(sweep(VARIANTS, PAPER_FREQUENCIES))
    diag_band_ds = sweep(VARIANTS, _band_grid())
    absorbed_share = 100.0 * points.absorbed_segment / points.input_power
    absorbed_band = 100.0 * _integral_ln_f(band.absorbed_segment) / _integral_ln_f(band.input_power)
    per_point = diag_band_ds.inertia + diag_band_ds.loss + diag_band_ds.elasticity
    seg_power = xr.concat([per_point.where(diag_band_ds.point_segment == s).sum("point") for s in SEGMENTS],
                          dim=xr.DataArray(list(SEGMENTS), dims="segment"))
    diag_band = 100.0 * _integral_ln_f(seg_power) / _integral_ln_f(diag_band_ds.total)
    band_label = f"{BAND[0]:g}-{BAND[1]:g} Hz"
    cols = [f"{f:g} Hz" for f in PAPER_FREQUENCIES] + [band_label]

    def columns(at_points, at_band):
        a = at_points.transpose("variant", "segment", "frequency").values
        b = at_band.transpose("variant", "segment").values[..., None]
        return xr.DataArray(np.concatenate([a, b], axis=-1), dims=("variant", "segment", "column"),
                            coords={"variant": list(VARIANTS), "segment": list(SEGMENTS), "column": cols})

    absorbed = columns(absorbed_share, absorbed_band.where(absorbed_band > 0))
    diagonal = columns(diag_points.segment_share.transpose("variant", "segment", "frequency"), diag_band)
    power = xr.DataArray(np.concatenate([points.input_power.values,
                                         _integral_ln_f(band.input_power).values[:, None]
                                         / np.log(BAND[1] / BAND[0])], axis=-1),
                         dims=("variant", "column"), coords={"variant": list(VARIANTS), "column": cols})
    return {"iso": iso, "absorbed": absorbed, "diagonal": diagonal, "power": power, "columns": cols,
            "diag_total": diag_points}


def _fmt(x, digits=1) -> str:
    return "-" if not np.isfinite(x) else f"{x:.{digits}f}"


def _impedance_tables(iso: xr.Dataset) -> list[str]:
    z = iso.impedance.transpose("variant", "frequency")
    m = iso.apparent_mass.transpose("variant", "frequency")
    head = "| f [Hz] | " + " | ".join(f"`{v}`" for v in VARIANTS) + " |"
    rule = "|---|" + "---|" * len(VARIANTS)
    md = ["### Driving-point impedance F/V: modulus [N s/m] / phase [deg]", "", head, rule]
    for j, f in enumerate(iso.frequency.values):
        cells = [f"{abs(z.values[i, j]):.1f} / {np.degrees(np.angle(z.values[i, j])):.1f}" for i in range(len(VARIANTS))]
        md.append(f"| {f:g} | " + " | ".join(cells) + " |")
    md += ["", "### Apparent mass F/A: modulus [kg] / phase [deg]", "", head, rule]
    for j, f in enumerate(iso.frequency.values):
        cells = [f"{abs(m.values[i, j]):.3f} / {np.degrees(np.angle(m.values[i, j])):.1f}" for i in range(len(VARIANTS))]
        md.append(f"| {f:g} | " + " | ".join(cells) + " |")
    return md


def _distances(iso: xr.Dataset) -> dict[str, xr.DataArray]:
    z = iso.impedance
    ref = z.sel(variant=REFERENCE)
    db = 20.0 * np.log10(abs(z) / abs(ref))
    phase = xr.apply_ufunc(lambda a, b: np.degrees(np.angle(a / b)), z, ref)
    return {"modulus": np.sqrt((db**2).mean("frequency")), "phase": np.sqrt((phase**2).mean("frequency"))}


def _closest(values: dict[str, float]) -> str:
    return min(values, key=values.get)


def tables() -> str:
    """The report's markdown without the time-domain section and the figure links (fast, deterministic).

    Examples
    --------
    >>> text = tables()
    >>> "### Driving-point impedance" in text and "closest to `iso10068-z`" in text
    True
    """
    r = compute()
    iso, absorbed, diagonal, power, cols = r["iso"], r["absorbed"], r["diagonal"], r["power"], r["columns"]
    dong = [v for v in VARIANTS if v.startswith("dong")]
    md = ["## Driving-point impedance and apparent mass (ISO 10068 set-up: tool mass 0)", "",
          "Steady state, at the nominal one-third-octave centres 10-500 Hz (ISO 266). The impedance of a linear "
          "model does not depend on the force amplitude.", ""]
    md += _impedance_tables(iso)
    dist = _distances(iso)
    md += ["", f"### Distance from `{REFERENCE}` over the third-octave centres 10-500 Hz", "",
           "| variant | RMS of 20 log10(abs(Z)/abs(Z_ref)) [dB] | RMS phase difference [deg] |", "|---|---|---|"]
    for v in VARIANTS:
        if v != REFERENCE:
            md.append(f"| `{v}` | {float(dist['modulus'].sel(variant=v)):.2f} | "
                      f"{float(dist['phase'].sel(variant=v)):.2f} |")
    md += ["", "The apparent mass is Z/(iw): the same modulus ratio and phase difference, hence the same distances.",
           "", "## Absorbed power by body segment vs the paper's diagonal shares (200 N, 6 kg tool)", "",
           "Each cell: **diagonal share** (eq. 4.9: the paper's RMS powers of inertia, loss and elasticity of the "
           "segment's points, steady state) / **absorbed share** (time-mean power dissipated in the segment's "
           "dampers over the input power; rule: `harmonic.quantities.element_segments`), in %. "
           f"The {cols[-1]} column integrates both over ln f ({BAND_POINTS} log-spaced frequencies).", ""]
    md += ["| variant | segment | " + " | ".join(cols) + " |", "|---|---|" + "---|" * len(cols)]
    for v in VARIANTS:
        for s in SEGMENTS:
            cells = [f"{_fmt(float(diagonal.sel(variant=v, segment=s, column=c)))} / "
                     f"{_fmt(float(absorbed.sel(variant=v, segment=s, column=c)))}" for c in cols]
            md.append(f"| `{v}` | {s} | " + " | ".join(cells) + " |")
    md += ["", "Input power (time mean, = the sum of the absorbed powers) [W]; the band column is the mean over ln f:",
           "", "| variant | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for v in VARIANTS:
        md.append(f"| `{v}` | " + " | ".join(f"{float(power.sel(variant=v, column=c)):.3g}" for c in cols) + " |")

    # closest to ISO z
    md += ["", f"## Which Dong variant is closest to `{REFERENCE}` (the paper's reference)", "",
           "| measure | closest | values (V1 / V2 / V3 / V4) |", "|---|---|---|"]

    def row(name, values, unit):
        md.append(f"| {name} | `{_closest(values)}` | " + " / ".join(f"{values[v]:.2f}" for v in dong) + f" {unit} |")

    row("impedance modulus, 10-500 Hz", {v: float(dist["modulus"].sel(variant=v)) for v in dong}, "dB")
    row("impedance phase, 10-500 Hz", {v: float(dist["phase"].sel(variant=v)) for v in dong}, "deg")
    for c in cols:
        row(f"input power at {c}, abs(P/P_ref - 1)",
            {v: 100 * abs(float(power.sel(variant=v, column=c) / power.sel(variant=REFERENCE, column=c)) - 1)
             for v in dong}, "%")
    for c in cols:
        row(f"absorbed shares at {c}, largest segment difference",
            {v: float(abs(absorbed.sel(variant=v, column=c) - absorbed.sel(variant=REFERENCE, column=c)).max())
             for v in dong}, "points")
    for c in cols:
        row(f"diagonal shares at {c}, largest segment difference",
            {v: float(abs(diagonal.sel(variant=v, column=c) - diagonal.sel(variant=REFERENCE, column=c)).max())
             for v in dong}, "points")
    rel = r["diag_total"].relative_error
    for f in PAPER_FREQUENCIES:
        row(f"diagonal total at {f:g} Hz, abs(IG - 100) (Table 5, steady)",
            {v: float(rel.sel(variant=v, frequency=f)) for v in dong}, "%")

    # disagreements
    gap = diagonal - absorbed
    md += ["", f"## Where the bookkeeping share and the absorbed share disagree (by more than {DISAGREE:g} points)",
           ""]
    rows = [(float(gap.sel(variant=v, segment=s, column=c)), v, s, c) for v in VARIANTS for s in SEGMENTS
            for c in cols if np.isfinite(float(gap.sel(variant=v, segment=s, column=c)))
            and abs(float(gap.sel(variant=v, segment=s, column=c))) > DISAGREE]
    count = len(rows)
    total = int(np.isfinite(gap.values).sum())
    mean_gap = abs(gap).mean(("variant", "segment"))
    md.append("The diagonal terms are not energy flows: the inertia and elasticity terms have zero mean (energy "
              "stored and returned within a period) and the exchange terms of each row, left out of the paper's "
              "shares, move power between neighbouring points; the absorbed share counts only what the dampers "
              "dissipate. Mean abs(diagonal - absorbed) over the segments and variants: "
              + ", ".join(f"{c}: {float(mean_gap.sel(column=c)):.1f}" for c in cols) + " points. "
              f"{count} of the {total} (variant, segment, column) cells differ by more than {DISAGREE:g} "
              "percentage points. The largest:")
    md += ["", "| variant | segment | at | diagonal [%] | absorbed [%] | difference [points] |", "|---|---|---|---|---|---|"]
    for g, v, s, c in sorted(rows, key=lambda x: -abs(x[0]))[:12]:
        md.append(f"| `{v}` | {s} | {c} | {float(diagonal.sel(variant=v, segment=s, column=c)):.1f} | "
                  f"{float(absorbed.sel(variant=v, segment=s, column=c)):.1f} | {g:+.1f} |")
    return "\n".join(md)


def _figures(fig_dir: Path) -> list[Path]:
    from ..plot import pyplot
    from ..plot.responses import plot_absorbed_segment, plot_apparent_mass, plot_impedance
    from ..responses import responses

    plt = pyplot()
    fig_dir.mkdir(parents=True, exist_ok=True)
    dense = responses(VARIANTS, np.geomspace(5.0, 1000.0, 300), tool_mass=0.0)
    paths = []
    for name, draw in (("impedance", plot_impedance), ("apparent-mass", plot_apparent_mass)):
        fig, axes = plt.subplots(1, 2, figsize=(14, 5))
        draw(dense, ax=axes[0])
        draw(dense, part="phase", ax=axes[1])
        fig.tight_layout()
        paths.append(fig_dir / f"biodynamics-{name}.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    paper = responses(VARIANTS, np.geomspace(5.0, 1000.0, 300))
    fig, axes = plt.subplots(1, 3, figsize=(20, 5))
    for ax, s in zip(axes, SEGMENTS):
        plot_absorbed_segment(paper, s, ax=ax)
    fig.tight_layout()
    paths.append(fig_dir / "biodynamics-absorbed-segments.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    r = compute()
    fig, axes = plt.subplots(1, len(r["columns"]), figsize=(4.2 * len(r["columns"]), 5.5), sharey=True)
    for ax, c in zip(axes, r["columns"]):
        x = np.arange(len(VARIANTS))
        for k, (name, data, hatch) in enumerate((("diagonal", r["diagonal"], "//"), ("absorbed", r["absorbed"], ""))):
            bottom = np.zeros(len(VARIANTS))
            for si, s in enumerate(SEGMENTS):
                h = np.nan_to_num(data.sel(segment=s, column=c).values)
                ax.bar(x + (k - 0.5) * 0.4, h, 0.38, bottom=bottom, color=f"C{si}", hatch=hatch, edgecolor="white",
                       label=f"{s} ({name})" if c == r["columns"][0] else None)
                bottom += h
        ax.set_xticks(x, [v.replace("dong2007-", "").replace("iso10068-", "ISO ") for v in VARIANTS], rotation=45)
        ax.set_title(c)
    axes[0].set_ylabel("Share of the segment [%] (left bar: diagonal, right: absorbed)")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=6, fontsize="small")
    fig.suptitle("Paper's diagonal shares (hatched) vs absorbed power (solid) per body segment, 200 N, 6 kg tool")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    paths.append(fig_dir / "biodynamics-shares.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def _names(variants) -> str:
    if variants == "all":
        return "the paper's five systems"
    if isinstance(variants, str) and variants.startswith("random:"):
        return f"{variants.split(':', 1)[1]} random networks (validation.biodynamics.random_networks)"
    return ", ".join(f"`{v}`" for v in variants)


def _crosscheck_section(groups) -> list[str]:
    from validation.biodynamics import TOLERANCE, flows_crosscheck

    r = flows_crosscheck(groups)
    md = ["## Time-domain cross-check", "",
          "`validation.simulate(..., flows=True)` integrates the input power F z'_d and the power of every "
          "element's damper c_e (z'_a - z'_b)^2 from its own time series (DOP853, rtol = atol = 1e-10 on the "
          "amplitude-scaled state, quadrature states): their means over the late window (whole periods after the "
          "slowest mode has decayed by exp(-30)) against `harmonic.responses`; and, over [0, T] from rest, "
          "T (mean input - sum mean absorbed) against the energy E(T) stored at T. "
          f"Cases: {r.attrs['cases']} ("
          + "; ".join(f"{_names(g['variants'])} at {', '.join(f'{f:g}' for f in g['frequency'])} Hz over "
                      f"{g['duration']:g} s" for g in groups) + ").", "",
          "| quantity | max abs(numeric / closed - 1) |", "|---|---|"]
    for name, label in (("input_power", "input power (late window)"), ("absorbed", "absorbed power per element "
                                                                                     "(late window)"),
                        ("energy_balance", "energy balance from rest (relative to T x mean input)")):
        md.append(f"| {label} | {float(abs(r[name]).max()):.1e} |")
    md += ["", f"Tolerance {TOLERANCE:g}: {'met' if r.attrs['worst'] <= TOLERANCE else 'NOT met'} "
               f"(worst {r.attrs['worst']:.1e}); simulation wall time "
               f"{float(r.wall_time.sum()):.0f} s in all."]
    return md


def build_report(out_dir: str | Path = "reports", *, crosscheck: str = "full") -> Path:
    """Write ``<out_dir>/biodynamics.md`` and its figures in ``<out_dir>/figures``; return the path.

    ``crosscheck``: ``"full"`` (:data:`validation.biodynamics.FULL`, a few minutes),
    ``"quick"`` (the test suite's cases) or ``"none"``.
    """
    from validation.biodynamics import FULL, QUICK

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = _figures(out / "figures")
    md = ["# Biodynamic responses and the true power flow", "",
          f"Generated by `python -m harmonic.reports.biodynamics` (harmonic {__version__}). Models: the paper's five "
          "systems and ISO 10068 x and y. Definitions: `harmonic.responses` (user guide: Biodynamic quantities, docs/guide/biodynamics.rst).", ""]
    md += [f"![impedance](figures/{figs[0].name})", "", f"![apparent mass](figures/{figs[1].name})", ""]
    md.append(tables())
    md += ["", f"![shares](figures/{figs[3].name})", "", f"![absorbed](figures/{figs[2].name})", ""]
    if crosscheck != "none":
        md += _crosscheck_section(FULL if crosscheck == "full" else QUICK)
    from .common import publish_text

    return publish_text(out / REPORT_NAME, "\n".join(md) + "\n")


def main(argv: list[str] | None = None) -> int:
    """``python -m harmonic.reports.biodynamics [--out DIR] [--crosscheck full|quick|none]``."""
    p = argparse.ArgumentParser(prog="python -m harmonic.reports.biodynamics",
                                description="Regenerate reports/biodynamics.md and its figures.")
    p.add_argument("--out", default="reports", help="output directory (default: reports)")
    p.add_argument("--crosscheck", choices=("full", "quick", "none"), default="full",
                   help="time-domain cross-check: full (a few minutes, the default), quick or none")
    args = p.parse_args(argv)
    print(f"wrote {build_report(args.out, crosscheck=args.crosscheck)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
