"""``python -m harmonic.reports.impact``: the paper's comparison redone under impact-tool pulses and grinder noise.

Regenerates ``reports/impact-tools.md`` (issue 12, item 6) from :func:`harmonic.respond`:

- half-sine pulse trains of 500 N peak, blow rates 20-60 Hz, widths 1-10 ms
  (:data:`RATES`, :data:`WIDTHS`), exact (solved piece by piece, no harmonics):
  Table-5-like ``|IG - 100|`` of Dong V1-V4 against ISO 10068 z, the segment shares,
  and the error of harmonic sums against the exact trains (the earlier report kept
  :data:`HARMONICS` harmonics);
- a broadband grinder-like random force (:data:`GRINDER`, one-third-octave RMS
  values, the band table printed in the report);
- the paper's sines (16, 30, 60, 90 Hz, 200 N, steady state) for comparison;
- which variant is closest to ISO under each;
- ``a_hw`` and ``A(8)`` (for :data:`HOURS` hours a day) beside the powers.

Examples
--------
>>> text = render(compute(quick=True))
>>> text.splitlines()[0]
'# Impact tools and grinders: the power distribution under pulses and noise'
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from ..catalog import REFERENCE

__all__ = ["compute", "render", "write", "main", "RATES", "WIDTHS", "HARMONICS", "GRINDER", "HOURS", "PEAK"]

PEAK = 500.0
RATES = (20.0, 30.0, 40.0, 50.0, 60.0)
WIDTHS = (1e-3, 2e-3, 4e-3, 7e-3, 10e-3)
#: Harmonics of the truncated sums the report compares with the exact trains (the earlier report's H).
HARMONICS = 200
#: One-third-octave centres [Hz] and force RMS per band [N] of the grinder-like spectrum.
GRINDER = ((31.5, 2.0), (40, 3.0), (50, 4.0), (63, 5.0), (80, 6.0), (100, 8.0), (125, 10.0), (160, 10.0),
           (200, 8.0), (250, 6.0), (315, 5.0), (400, 4.0), (500, 3.0), (630, 2.0), (800, 1.5), (1000, 1.0))
HOURS = 2.0
_SINES = (16.0, 30.0, 60.0, 90.0)


def compute(*, quick: bool = False) -> dict:
    """All the Datasets of the report (``quick``: fewer rates, widths and harmonics, for tests)."""
    from ..compare import compare
    from ..excitation import PulseTrain, RandomBands, Sine
    from ..respond import respond

    rates = RATES[::2] if quick else RATES
    widths = WIDTHS[::2] if quick else WIDTHS
    H = 30 if quick else HARMONICS
    out = {"rates": rates, "widths": widths, "H": H}
    out["by_rate"] = respond("all", PulseTrain(PEAK, list(rates), 4e-3))
    out["by_width"] = respond("all", PulseTrain(PEAK, 30.0, list(widths)))
    out["c_rate"], out["c_width"] = compare(out["by_rate"]), compare(out["by_width"])
    out["by_rate_H"] = respond("all", [PulseTrain(PEAK, r, 4e-3, harmonics=H).to_periodic() for r in rates])
    out["by_width_H"] = respond("all", [PulseTrain(PEAK, 30.0, w, harmonics=H).to_periodic() for w in widths])
    extremes = ((20.0, 10e-3), (60.0, 1e-3))
    out["extreme"] = respond("all", [PulseTrain(PEAK, r, w) for r, w in extremes])
    conv = {}
    for h in ((25, 50) if quick else (25, 50, 100, 200, 400)):
        conv[h] = respond("all", [PulseTrain(PEAK, r, w, harmonics=h).to_periodic() for r, w in extremes])
    out["convergence"] = conv
    grinder = RandomBands.third_octave([c for c, _ in GRINDER], [r for _, r in GRINDER])
    out["grinder"] = respond("all", grinder)
    out["c_grinder"] = compare(out["grinder"])
    out["sines"] = respond("all", [Sine(f, 200.0) for f in _SINES])
    out["c_sines"] = compare(out["sines"])
    return out


def _md(header, rows) -> str:
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "|".join(":---" if i == 0 else "---:"
                                                                    for i in range(len(header))) + "|",
                      *("| " + " | ".join(r) + " |" for r in rows)])


def _variants(c) -> list[str]:
    return [str(v) for v in c.variant.values if str(v) != REFERENCE]


def _closest(c) -> tuple[str, float]:
    err = c.relative_error.sel(variant=_variants(c)).mean(("excitation", "frequency"))
    i = int(np.argmin(err.values))
    return _variants(c)[i], float(err.values[i])


def render(r: dict) -> str:
    """The report as markdown."""
    from ..weighting import daily_exposure

    rates, widths, H = r["rates"], r["widths"], r["H"]
    L = ["# Impact tools and grinders: the power distribution under pulses and noise", "",
         "Regenerate with `python -m harmonic.reports.impact`. Steady state, tool mass 6 kg, reference "
         f"{REFERENCE}; all numbers from `harmonic.respond` (closed form: the pulse trains exact, solved piece "
         "by piece over a period with no harmonic truncation; spectral integrals to 1e-11 for noise). The static "
         "feed force (the pulses' mean) is excluded from the vibration.", ""]
    L += ["## Half-sine pulse trains, 500 N peak", "",
          f"### abs(IG - 100) [%] against {REFERENCE} (as Table 5), width 4 ms, by blow rate", ""]
    c = r["c_rate"]
    L.append(_md(["variant", *[f"{x:g} Hz" for x in rates]],
                 [[v, *(f"{x:.1f}" for x in c.relative_error.sel(variant=v).values.ravel())]
                  for v in _variants(c)]))
    L += ["", "### abs(IG - 100) [%], blow rate 30 Hz, by pulse width", ""]
    c = r["c_width"]
    L.append(_md(["variant", *[f"{x * 1e3:g} ms" for x in widths]],
                 [[v, *(f"{x:.1f}" for x in c.relative_error.sel(variant=v).values.ravel())]
                  for v in _variants(c)]))
    L += ["", "### Segment shares [%] (eq. 4.9; Dong's z3 + z4 summed), 30 Hz, 4 ms", ""]
    c = r["c_rate"]
    j = int(np.argmin(np.abs(np.asarray(rates) - 30.0)))
    L.append(_md(["variant", *[str(s) for s in c.segment.values]],
                 [[str(v), *(f"{x:.1f}" for x in c.segment_share.sel(variant=v).isel(excitation=j).values.ravel())]
                  for v in c.variant.values]))
    L += ["", "### Powers and exposure, width 4 ms", "",
          f"a_hw: Wh-weighted RMS acceleration of the handle (ISO 5349-1); A(8) for {HOURS:g} h a day.", ""]
    ds = r["by_rate"]
    rows = []
    for j, rate in enumerate(rates):
        for v in ds.variant.values:
            one = ds.sel(variant=v).isel(excitation=j, frequency=0)
            rows.append([f"{rate:g} Hz", str(v), f"{float(one.total):.4g}", f"{float(one.input_power):.4g}",
                         f"{float(one.a_rms):.3g}", f"{float(one.a_hw):.3g}",
                         f"{float(daily_exposure(float(one.a_hw), HOURS)):.3g}"])
    L.append(_md(["rate", "variant", "total [W]", "input [W]", "a_rms [m/s²]", "a_hw [m/s²]", "A(8) [m/s²]"], rows))
    L += ["", "### From truncated to exact", "",
          f"The earlier version of this report summed the pulse trains over H = {H} harmonics; they are now "
          "exact. Largest relative change that makes in the tables above (worst over variants, rates and widths):",
          ""]
    rows = []
    for key in ("total", "input_power", "a_rms", "a_hw"):
        worst = max(float(np.max(np.abs(r[f"{t}_H"][key].values / r[t][key].values - 1)))
                    for t in ("by_rate", "by_width"))
        rows.append([key, _rel(worst)])
    L.append(_md(["quantity", f"abs(H = {H} / exact - 1)"], rows))
    L += ["", "Relative error of the total power of a harmonic sum of H harmonics against the exact train, worst "
              "over the variants, for the extreme cases (20 Hz with 10 ms pulses; 60 Hz with 1 ms pulses, the "
              "slowest to converge, |F_k| ~ 1/k^2 up to k ~ 1 / (rate width)):", ""]
    conv, ex = r["convergence"], r["extreme"].total.values
    rows = [[f"{h}", *(_rel(float(np.max(np.abs(conv[h].total.values[:, j] / ex[:, j] - 1)))) for j in range(2))]
            for h in sorted(conv)]
    L.append(_md(["H", "20 Hz, 10 ms", "60 Hz, 1 ms"], rows))
    L += ["", "## Grinder-like broadband random force", "",
          "Stationary Gaussian force, one-third-octave RMS values (band edges 10^((n +- 0.5)/10) Hz):", ""]
    g = r["grinder"]
    L.append(_md(["centre [Hz]", "f_lo [Hz]", "f_hi [Hz]", "RMS [N]", "PSD [N²/Hz]"],
                 [[f"{c:g}", f"{lo:.2f}", f"{hi:.2f}", f"{rms:g}", f"{S:.4g}"]
                  for (c, rms), (lo, hi, S) in zip(GRINDER, _grinder_table())]))
    c = r["c_grinder"]
    L += ["", "| variant | total [W] | input [W] | a_hw [m/s²] | A(8) [m/s²] | IG [%] | abs(IG - 100) [%] | "
              "integration error |", "|:---|---:|---:|---:|---:|---:|---:|---:|"]
    for v in g.variant.values:
        one = g.sel(variant=v).isel(excitation=0, frequency=0)
        cc = c.sel(variant=v).isel(excitation=0, frequency=0)
        L.append(f"| {v} | {float(one.total):.4g} | {float(one.input_power):.4g} | {float(one.a_hw):.3g} | "
                 f"{float(daily_exposure(float(one.a_hw), HOURS)):.3g} | {float(cc.ig):.1f} | "
                 f"{float(cc.relative_error):.1f} | {_below(float(one.integration_error))} |")
    L += ["", "Segment shares [%]:", ""]
    L.append(_md(["variant", *[str(s) for s in c.segment.values]],
                 [[str(v), *(f"{x:.1f}" for x in c.segment_share.sel(variant=v).values.ravel())]
                  for v in c.variant.values]))
    L += ["", "## Which variant is closest to ISO 10068", "",
          "Mean abs(IG - 100) over the cases of each excitation family (sines: the paper's steady state; the "
          "paper's own Table 5 is the 300 s window, see paper-reproduction.md):", ""]
    rows = []
    for name, key in (("sines 16/30/60/90 Hz, 200 N", "c_sines"), ("half-sine pulses, 4 ms, by rate", "c_rate"),
                      ("half-sine pulses, 30 Hz, by width", "c_width"), ("grinder noise", "c_grinder")):
        v, e = _closest(r[key])
        rows.append([name, v, f"{e:.1f}"])
    L.append(_md(["excitation", "closest variant", "mean abs(IG - 100) [%]"], rows))
    L.append("")
    return "\n".join(L)


#: Estimated errors below this are printed as ``< 1e-12``: their digits are round-off and differ between CPUs.
ERROR_FLOOR = 1e-12


#: Relative differences below this are printed as ``< 1e-10``: the accuracy standard of both methods compared.
DIFFERENCE_FLOOR = 1e-10


def _rel(x: float) -> str:
    """A relative difference as a cell: ``< 1e-10`` under :data:`DIFFERENCE_FLOOR`, else two digits."""
    return f"< {DIFFERENCE_FLOOR:.0e}" if x < DIFFERENCE_FLOOR else f"{x:.1e}"


def _below(error: float) -> str:
    """An error estimate as a cell: ``< 1e-12`` under :data:`ERROR_FLOOR`, else one digit (``3e-09``)."""
    return f"< {ERROR_FLOOR:.0e}" if error < ERROR_FLOOR else f"{error:.0e}"


def _grinder_table():
    from ..excitation import RandomBands

    return RandomBands.third_octave([c for c, _ in GRINDER], [r for _, r in GRINDER]).bands


def write(out: str | os.PathLike = "reports", *, quick: bool = False) -> Path:
    """Compute and write ``<out>/impact-tools.md`` atomically; return its path."""
    from .common import publish_text

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return publish_text(out / "impact-tools.md", render(compute(quick=quick)))


def main(argv: list[str] | None = None) -> int:
    """``python -m harmonic.reports.impact [--out DIR] [--quick]``."""
    import argparse

    p = argparse.ArgumentParser(prog="python -m harmonic.reports.impact", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="reports", help="directory of impact-tools.md (default: reports)")
    p.add_argument("--quick", action="store_true", help="fewer cases (a test run)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    print(f"wrote {write(args.out, quick=args.quick)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
