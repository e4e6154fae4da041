"""The exposure report: a worked ISO 5349-1 assessment of two synthetic tools and where their energy goes.

``python -m harmonic.reports.exposure [--out reports] [--quick] [--seconds S]`` writes
``<out>/exposure.md`` and its figures ``<out>/figures/exposure-*.png``
(atomically): the synthetic rotary hammer and angle grinder of
:mod:`harmonic.synthetic` (how they are made is stated in the report), their
exposure table (a_hw per axis, a_hv, A(8), EU action and limit values, points,
D_y, impulsiveness), spectra and running a_hw, the power the ISO 10068 x/y/z
models absorb per segment under each recording (periodic and random readings),
and the accuracy figures: digital Wh against the analogue one, the FFT
weighting against the filter, the recording path against respond(Periodic), the
Welch coverage and the time-domain check of the absorbed power.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["compute", "render", "tables", "write", "main", "MODELS", "TASKS", "SECONDS"]

#: The tri-axial models: ISO 10068 x, y, z.
MODELS = {"x": "iso10068-x", "y": "iso10068-y", "z": "iso10068-z"}
#: Daily durations of the two tasks.
TASKS = {"rotary hammer (synthetic)": "1.5h", "grinder (synthetic)": "2h"}
#: Length of the synthetic records of the report [s] (``--seconds``: shorter for a quick run).
SECONDS = 8.0
RATES = (2825.0, 3000.0, 5000.0, 8192.0, 10_000.0, 10_240.0, 12_800.0, 25_600.0, 48_000.0, 96_000.0)


def _md(head, rows) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def compute(*, quick: bool = False, seconds: float = SECONDS, time_domain: bool = True) -> dict:
    """Every number of the report (a dict).

    ``quick``: fewer time-domain and coverage cases; ``seconds``: the length of
    the two synthetic records (whole blows and turns: a multiple of 0.05 s);
    ``time_domain=False`` leaves out the time-stepping check (``res["td"]`` is None).
    """
    import harmonic
    from harmonic.digital import wh_digital_error
    from harmonic.excitation import Periodic
    from harmonic.synthetic import grinder, rotary_hammer
    from validation.prescribed import simulate_prescribed

    start = time.perf_counter()
    recs = [rotary_hammer(seconds=seconds), grinder(seconds=seconds)]
    ds = harmonic.exposure(recs, durations=list(TASKS.values()))
    fft = harmonic.exposure(recs, durations=list(TASKS.values()), method="fft", spectra=False)
    body = {}
    for r in recs:
        body[r.name] = {as_: harmonic.respond(MODELS, r, as_=as_) for as_ in ("periodic", "random")}
    # the recording path against respond(Periodic) of the same lines
    r = recs[1]
    per = body[r.name]["periodic"]
    x = r.select("z").samples[0]
    H = int(per.harmonics.values.ravel()[-1])
    same = harmonic.respond("iso10068-z", Periodic.from_samples(x, r.rate / x.size, harmonics=H,
                                                                 quantity="acceleration"))
    a = per.sel(axis="z")
    path_diff = max(float(np.nanmax(np.abs(a[v].values.ravel() - same[v].values.ravel())
                                    / np.abs(same[v].values.ravel()).max()))
                    for v in ("absorbed", "input_power", "a_hw", "total"))
    # the time domain: short versions (1 s at 4096 Hz, lines to 200 Hz; quick: 50 Hz) of both tools
    fmax = 50.0 if quick else 200.0
    td = [] if time_domain else None
    for make in (rotary_hammer, grinder)[:(1 if quick else 2) if time_domain else 0]:
        short = make(seconds=1.0, rate=4096.0)
        for axis in ("z",) if quick else ("x", "y", "z"):
            model = MODELS[axis]
            one = short.select(axis)
            resp = harmonic.respond(model, one, as_="periodic", fmax=fmax)
            sim = simulate_prescribed(model, one.samples[0], one.rate, fmax=fmax, rtol=1e-10)
            ab = resp.absorbed.values.ravel()[:sim["absorbed"].size]
            td.append((short.name, axis, model, float(resp.input_power.item()), sim["input_power"],
                       float(np.max(np.abs(ab / sim["absorbed"] - 1))), sim["seconds"]))
    # Welch coverage on Gaussian white noise of known PSD
    rng = np.random.default_rng(5349)
    inside, total = 0, 0
    for _ in range(3 if quick else 12):
        rate, s = 8192.0, 2.0
        sp = harmonic.spectrum(harmonic.Recording(s * rng.standard_normal((3, int(rate * 30))), rate))
        true = np.sqrt(2 * s * s / rate * (sp.band_upper - sp.band_lower)).values
        lo = sp.band_rms_low.sel(weighting="unweighted").values
        hi = sp.band_rms_high.sel(weighting="unweighted").values
        inside += int(((lo <= true) & (true <= hi)).sum())
        total += lo.size
    return {"ds": ds, "fft": fft, "body": body, "recs": recs, "path_diff": path_diff, "td": td, "record": seconds,
            "wh": [(rate, wh_digital_error(rate)) for rate in RATES], "coverage": (inside, total), "td_fmax": fmax,
            "seconds": time.perf_counter() - start}


def render(res: dict, figures: str = "figures") -> str:
    """The Markdown of the report."""
    ds, fft = res["ds"], res["fft"]
    length = res.get("record", SECONDS)
    sway = round(0.7 * length) / length                          # the grinder's hand sway (harmonic.synthetic.grinder)
    L = ["# Exposure to hand-arm vibration from recordings: two synthetic tools", "",
         "Regenerate with `python -m harmonic.reports.exposure` (writes this file and `figures/exposure-*.png`).", "",
         "**The two recordings are synthetic**, made by `harmonic.synthetic` (no measured data): both are exactly "
         f"periodic {length:g}-s tri-axial records at 10.24 kHz, every component on the record's FFT lines, seeds fixed.", "",
         "- *Rotary hammer*, 40 blows per second. Each blow is a push, a half-sine `P sin(pi t / 2.5 ms)`, then a "
         "ringing of the tool body `R exp(-t / 1.2 ms) sin(2 pi f t)`; z (the hammering axis) P = 180, R = 300 m/s^2, "
         "f = 330 Hz; x 60, 110 m/s^2, 410 Hz; y 45, 90 m/s^2, 270 Hz; the pulses less their mean; plus Gaussian "
         "noise on the lines 10-1400 Hz (RMS 4, 3, 3 m/s^2 on z, x, y). Daily duration 1.5 h.",
         "- *Angle grinder* at 8400 rpm (140 Hz): a rotating unbalance in the plane of the disc, 40 m/s^2 cos/sin on "
         "x/y with its second harmonic (8 m/s^2) and 6 m/s^2 axially on z; grinding noise, Gaussian on the lines "
         f"40-1400 Hz (RMS 14, 14, 8 m/s^2); a {sway:g} Hz hand sway of 0.5 m/s^2 (below the Wh band). Daily "
         "duration 2 h.", "",
         "## Daily exposure (ISO 5349-1, EU Directive 2002/44/EC)", ""]
    axes = [str(a) for a in ds.axis.values]
    rows = []
    for i, name in enumerate(ds.task.values):
        one = ds.isel(task=i)
        rows.append([name, f"{float(one.duration):g}"] + [f"{v:.2f}" for v in one.a_hw.values]
                    + [f"{float(one.a_hv):.2f}", f"{float(one.partial_A8):.2f}", f"{float(one.points):.0f}",
                       f"{float(one.time_to_action) * 60:.0f} min", f"{float(one.time_to_limit):.2f} h"])
    L.append(_md(["task", "T [h]"] + [f"a_hw,{a} [m/s^2]" for a in axes]
                 + ["a_hv [m/s^2]", "A_i(8) [m/s^2]", "points", "to action value", "to limit value"], rows))
    L += ["", f"**A(8) = {float(ds.A8):.2f} m/s^2: {ds.attrs['verdict']}** (action value 2.5, limit value 5 m/s^2); "
          f"{float(ds.points_total):.0f} exposure points (100 = the action value, 400 = the limit value); "
          f"D_y = 31.8 A(8)^-1.06 = {float(ds.years_to_blanching):.1f} years to 10 % prevalence of finger blanching "
          "(ISO 5349-1 Annex C). The times to the values are for each task alone.", "",
          "Impulsiveness, unweighted / Wh-weighted (the record less its mean):", ""]
    rows = []
    for i, name in enumerate(ds.task.values):
        for a in axes:
            one = ds.isel(task=i).sel(axis=a)
            f = lambda v: f"{float(one[v].sel(weighting='unweighted')):.3g} / {float(one[v].sel(weighting='Wh')):.3g}"  # noqa: E731
            rows.append([name, a, f("peak"), f("crest_factor"), f("kurtosis"), f("rmq"), f("rmq8")])
    L.append(_md(["task", "axis", "peak [m/s^2]", "crest factor", "kurtosis", "r.m.q. [m/s^2]",
                  "r.m.q.(8) [m/s^2]"], rows))
    dev = float(np.max(np.abs(20 * np.log10(ds.a_hw.values / fft.a_hw.values))))
    L += ["", f"The a_hw above come from the digital Wh filter; the exact FFT weighting of the same (periodic) "
          f"records differs by at most {dev:.1e} dB (A(8) {float(fft.A8):.5f} vs {float(ds.A8):.5f} m/s^2).", "",
          f"![spectra, hammer]({figures}/exposure-spectra-1.png)", f"![spectra, grinder]({figures}/exposure-spectra-2.png)",
          "", f"![running a_hw, hammer]({figures}/exposure-running-1.png)",
          f"![running a_hw, grinder]({figures}/exposure-running-2.png)", "",
          "## Where the energy goes: the ISO 10068 x, y, z models under each recording", "",
          "Each axis of the recording is prescribed as the handle acceleration of the ISO 10068 model of that "
          "direction (tool mass 6 kg on the drive point; the directions independent); time-mean absorbed power per "
          "body segment [W]. *Periodic*: the record as one period, its FFT lines to 1412.5 Hz (exact for these "
          "records). *Random*: the Welch one-third-octave band PSDs 6.3-1250 Hz as stationary Gaussian bands (each "
          "band's power spread flat over the band, lines below 5.6 Hz left out).", ""]
    rows = []
    for name, readings in res["body"].items():
        for as_, r in readings.items():
            for a in axes:
                seg = r.absorbed_segment.sel(axis=a).values.ravel()
                rows.append([name, as_, f"{a} ({r.axis_variant.sel(axis=a).item()})"] + [f"{v:.4f}" for v in seg]
                            + [f"{float(r.input_power.sel(axis=a).item()):.4f}", ""])
            tot = r.absorbed_segment_total.values.ravel()
            share = 100 * tot / tot.sum()
            ci = ""
            if "input_power_low" in r:
                ci = (f"{float(r.input_power_low.sum('axis').item()):.3f}-"
                      f"{float(r.input_power_high.sum('axis').item()):.3f}")
            rows.append([name, as_, "**x+y+z**"] + [f"**{v:.4f}** ({s:.0f} %)" for v, s in zip(tot, share)]
                        + [f"**{float(r.input_power_total.item()):.4f}**", ci])
    segs = [str(s) for s in next(iter(res["body"].values()))["periodic"].segment.values]
    L.append(_md(["tool", "reading", "axis (model)"] + [f"{s} [W]" for s in segs]
                 + ["input [W]", "input 95 % interval [W]"], rows))
    hp = res["body"]["rotary hammer (synthetic)"]["periodic"]
    gp = res["body"]["grinder (synthetic)"]["periodic"]
    hs = hp.absorbed_segment_total.values.ravel()
    gs = gp.absorbed_segment_total.values.ravel()
    def most(r, what):
        v = r.absorbed_segment.isel(segment=0) if what == "shoulder" else r.input_power
        v = v.squeeze()
        a = str(v.axis.values[int(np.argmax(v.values))])
        return a, 100 * float(v.max()) / float(v.sum())

    L += ["", "What the models say: under the hammer, "
          f"{100 * hs[-1] / hs.sum():.0f} % of the absorbed power is in the hand-tool segment and "
          f"{100 * hs[0] / hs.sum():.0f} % reaches the shoulder and upper arm; the {most(hp, 'input')[0]} axis "
          f"carries {most(hp, 'input')[1]:.0f} % of the input. Under the grinder {100 * gs[-1] / gs.sum():.0f} % "
          f"stays in the hand and {100 * gs[0] / gs.sum():.0f} % reaches the shoulder; the in-plane "
          f"{most(gp, 'input')[0]} axis carries the most input ({most(gp, 'input')[1]:.0f} %), but the shoulder's "
          f"share comes from the {most(gp, 'shoulder')[0]} axis ({most(gp, 'shoulder')[1]:.0f} %: the slow hand "
          "sway, below the Wh band, which the weighting ignores and the arm's low modes absorb). The hand-arm "
          f"weighting ranks the hammer worse (a_hv {float(ds.a_hv[0]):.1f} vs {float(ds.a_hv[1]):.1f} m/s^2) and "
          f"the body absorbs more of it ({hp.input_power_total.item():.2f} vs {gp.input_power_total.item():.2f} W). "
          "The random reading of the grinder overstates its tonal 140 Hz line (spread over the 125 Hz band, where "
          "Wh is larger) and drops the sub-band sway, hence its near-zero shoulder share: for tonal records the "
          "periodic reading is the exact one.",
          "", f"![absorbed power, hammer]({figures}/exposure-hammer-absorbed.png)",
          f"![absorbed power, grinder]({figures}/exposure-grinder-absorbed.png)", "",
          "## Accuracy", "",
          "Digital Wh (impulse invariance + 2-tap alias correction, 4 second-order sections) against the analogue "
          "ISO 8041 Wh, largest |20 log10(|H| / |Wh|)| over 5.62-1412.5 Hz up to rate/8:", ""]
    L.append(_md(["rate [Hz]"] + [f"{r:g}" for r, _ in res["wh"]],
                 [["error [dB]"] + [f"{e:.2g}" for _, e in res["wh"]]]))
    inside, total = res["coverage"]
    L += ["", f"- Recording path against `respond` of the same `Periodic` acceleration (grinder z, "
          f"{int(gp.harmonics.values.ravel()[-1])} lines): largest difference {res['path_diff']:.1e} relative "
          "(required <= 1e-9).",
          f"- Welch 95 % intervals of the band RMS on Gaussian white noise of known PSD: {inside} of {total} "
          f"band estimates ({100 * inside / total:.1f} %) cover the true value."]
    if res["td"] is None:                                # tables(): what does not depend on time stepping or the clock
        return "\n".join(L) + "\n"
    L += ["- Absorbed power from the recording (periodic reading) against DOP853 time stepping of the body driven by "
          "the recording itself (`validation.prescribed`; 1-s versions of the tools at 4096 Hz, lines to "
          f"{res.get('td_fmax', 200.0):g} Hz):", ""]
    L.append(_md(["recording", "axis", "model", "input, respond [W]", "input, time stepping [W]",
                  "max rel. diff. absorbed per element", "stepping [s]"],
                 [[n, a, m, f"{p:.6g}", f"{q:.6g}", f"{d:.1e}", f"{s:.1f}"] for n, a, m, p, q, d, s in res["td"]]))
    L += ["", f"Computed in {res['seconds']:.0f} s.", ""]
    return "\n".join(L)


def tables(*, seconds: float = SECONDS) -> str:
    """The report's markdown down to the Welch coverage line: every number but the time stepping and the clock.

    Deterministic (fixed seeds), so the committed report can be checked against
    it number by number; a few seconds.
    """
    return render(compute(seconds=seconds, time_domain=False))


def write(out: str | os.PathLike = "reports", *, quick: bool = False, seconds: float = SECONDS) -> Path:
    """Compute and write ``<out>/exposure.md`` and its figures atomically; return the report's path."""
    from ..io import publish
    from ..plot.common import write_figures
    from .common import publish_text
    from ..plot.exposure import plot_absorbed_axes, plot_band_spectra, plot_running

    out = Path(out)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    res = compute(quick=quick, seconds=seconds)
    ds = res["ds"]
    body = res["body"]
    jobs = [(f"exposure-spectra-{i + 1}.png", [lambda ax, i=i: plot_band_spectra(ds, task=i, ax=ax)])
            for i in range(ds.sizes["task"])]
    jobs += [(f"exposure-running-{i + 1}.png", [lambda ax, i=i: plot_running(ds, task=i, ax=ax)])
             for i in range(ds.sizes["task"])]
    jobs += [("exposure-hammer-absorbed.png",
              [lambda ax: plot_absorbed_axes(body["rotary hammer (synthetic)"]["periodic"], ax=ax)]),
             ("exposure-grinder-absorbed.png",
              [lambda ax: plot_absorbed_axes(body["grinder (synthetic)"]["periodic"], ax=ax)])]
    with tempfile.TemporaryDirectory(dir=figs) as tmpdir:
        for p in write_figures(tmpdir, jobs, panel=(8, 4.5)):
            publish(p, figs / p.name)
    return publish_text(out / "exposure.md", render(res))


def main(argv: list[str] | None = None) -> int:
    """``python -m harmonic.reports.exposure [--out DIR] [--quick]``: write the report, print its path."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m harmonic.reports.exposure", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="reports", help="directory of exposure.md and figures/ (default: reports)")
    parser.add_argument("--quick", action="store_true", help="fewer time-domain and coverage cases (a test run)")
    parser.add_argument("--seconds", type=float, default=SECONDS,
                        help=f"length of the synthetic records [s], a multiple of 0.05 (default {SECONDS:g})")
    ns = parser.parse_args(sys.argv[1:] if argv is None else argv)
    print(f"wrote {write(ns.out, quick=ns.quick, seconds=ns.seconds)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
