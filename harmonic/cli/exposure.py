"""``harmonic exposure``: daily hand-arm vibration exposure from recordings (ISO 5349-1, EU 2002/44/EC).

One recording per task (CSV/TSV, WAV or NetCDF/zarr, read by
:meth:`harmonic.Recording.read`) and its daily duration; prints a table per task
(a_hw per axis, a_hv, partial A(8), points, time to the action and limit values)
and the day's A(8) with the verdict against the EU action value (2.5 m/s^2) and
limit value (5 m/s^2), the exposure points and D_y (ISO 5349-1 Annex C).
``--json`` prints one JSON object instead: the keys ``a_hw`` (an object per
axis), ``a_hv``, ``A8``, ``points``, ``time_to_action``, ``time_to_limit`` [h],
``years_to_blanching`` (one task; with several, per-task objects under ``tasks``
and the day's ``A8``, ``points``, ``years_to_blanching``, ``verdict``);
infinite times (no vibration) are ``null``. ``--out`` writes the whole Dataset
(:func:`harmonic.exposure`) through :mod:`harmonic.io` (atomic); ``--plot DIR``
the spectra and running a_hw figures.

Errors (a bad file, column, value or flag): one line ``harmonic: error: ...``,
exit status 2, nothing written.

Examples
--------
>>> main(["missing.csv", "--duration", "2h"])
2
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..errors import HarmonicError
from .options import FORMAT, ErrorParser, guard, inputs_of

__all__ = ["main", "build_parser", "table", "as_json", "recording_variants", "respond_recording"]

_EXAMPLES = """\
examples:
  harmonic exposure grinder.csv --duration 2h
  harmonic exposure hammer.wav grinder.csv --duration 1.5h,30min --scale 0.01 --json
  harmonic exposure grinder.nc --duration 3h --out exposure.nc --plot figures/
"""


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``harmonic exposure``.

    Examples
    --------
    >>> a = build_parser().parse_args(["a.csv", "b.wav", "--duration", "2h,30min"])
    >>> a.files, a.duration, a.method
    (['a.csv', 'b.wav'], '2h,30min', 'filter')
    """
    p = ErrorParser(prog="harmonic exposure", formatter_class=FORMAT, epilog=_EXAMPLES,
                    description="Daily vibration exposure A(8) from tri-axial handle recordings (ISO 5349-1): "
                                "Wh-weighted a_hw per axis, the vibration total value a_hv, partial and total "
                                "A(8), the EU 2002/44/EC action (2.5 m/s^2) and limit (5 m/s^2) values with the "
                                "time to reach each, exposure points, years to 10 % finger blanching (Annex C), "
                                "and peak, crest factor, kurtosis and r.m.q., weighted and unweighted.")
    p.add_argument("files", nargs="+", metavar="FILE", help="one recording per task: .csv/.tsv, .wav, .nc, .zarr")
    p.add_argument("--duration", required=True, metavar="T[,T...]",
                   help="daily duration of each task: hours or 2h, 30min, 45s (comma list, one per file)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ", help="sampling rate (CSV without a time column)")
    p.add_argument("--columns", default=None, metavar="A,B,C",
                   help="CSV: the axis columns (default x,y,z); WAV: a name per channel")
    p.add_argument("--units", choices=("m/s^2", "g"), default=None, help="units of the values (default m/s^2)")
    p.add_argument("--scale", type=float, default=None, metavar="S",
                   help="calibration factor (WAV integer PCM: m/s^2 per count)")
    p.add_argument("--allow-clipped", action="store_true", help="accept clipped WAV samples")
    p.add_argument("--method", choices=("filter", "fft"), default="filter",
                   help="Wh by the digital filter (default) or exactly by FFT bins (records of whole periods)")
    p.add_argument("--running", choices=("linear", "exponential"), default="linear",
                   help="running a_hw: RMS over 1-s blocks (default) or exponential, 1-s time constant (ISO 8041)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--out", default=None, metavar="PATH", help="write the Dataset (.nc or .zarr)")
    p.add_argument("--plot", default=None, metavar="DIR", help="write the spectra and running a_hw figures here")
    return p


def _hours(x: float) -> str:
    if not math.isfinite(x):
        return "never"
    return f"{x:.2f} h" if x < 100 else f"{x:.3g} h"


def table(ds) -> str:
    """The printed table of an exposure Dataset.

    Examples
    --------
    >>> import numpy as np, harmonic
    >>> t = np.arange(20_000) / 10_000.0
    >>> ds = harmonic.exposure(harmonic.Recording(np.stack([5 * np.sin(2 * np.pi * 16 * t)] * 3), 10_000.0),
    ...                        durations=2.0, spectra=False)
    >>> print(table(ds).splitlines()[-1])
    A(8) = 2.73 m/s^2: at or above the action value (action 2.5, limit 5 m/s^2); 119 points; D_y = 11 years
    """
    axes = [str(a) for a in ds.axis.values]
    width = max(8, *(len(str(t)) for t in ds.task.values))
    head = (f"{'task':<{width}}  {'T':>6}  " + "  ".join(f"{'a_hw ' + a:>8}" for a in axes)
            + f"  {'a_hv':>7}  {'A_i(8)':>7}  {'points':>7}  {'to action':>10}  {'to limit':>10}")
    lines = [head, f"{'':<{width}}  {'[h]':>6}  " + "  ".join(f"{'[m/s^2]':>8}" for _ in axes)
             + f"  {'[m/s^2]':>7}  {'[m/s^2]':>7}"]
    for i, name in enumerate(ds.task.values):
        one = ds.isel(task=i)
        vals = "  ".join(f"{v:>8.3g}" if math.isfinite(v) else f"{'-':>8}" for v in one.a_hw.values)
        lines.append(f"{str(name):<{width}}  {float(one.duration):>6.3g}  {vals}  {float(one.a_hv):>7.3g}  "
                     f"{float(one.partial_A8):>7.3g}  {float(one.points):>7.0f}  "
                     f"{_hours(float(one.time_to_action)):>10}  {_hours(float(one.time_to_limit)):>10}")
    lines.append(f"A(8) = {float(ds.A8):.3g} m/s^2: {ds.attrs['verdict']} (action {ds.attrs['action_value']:g}, "
                 f"limit {ds.attrs['limit_value']:g} m/s^2); {float(ds.points_total):.0f} points; "
                 f"D_y = {float(ds.years_to_blanching):.2g} years")
    return "\n".join(lines)


def _num(x: float):
    return float(x) if math.isfinite(x) else None


def _task(one) -> dict:
    return {"a_hw": {str(a): _num(float(v)) for a, v in zip(one.axis.values, one.a_hw.values) if math.isfinite(v)},
            "a_hv": _num(float(one.a_hv)), "duration_h": float(one.duration), "partial_A8": _num(float(one.partial_A8)),
            "points": _num(float(one.points)), "time_to_action": _num(float(one.time_to_action)),
            "time_to_limit": _num(float(one.time_to_limit))}


def as_json(ds) -> dict:
    """The JSON object of an exposure Dataset (see the module docstring).

    Examples
    --------
    >>> import numpy as np, harmonic
    >>> t = np.arange(20_000) / 10_000.0
    >>> ds = harmonic.exposure(harmonic.Recording(5 * np.sin(2 * np.pi * 16 * t), 10_000.0), durations=2.0)
    >>> sorted(as_json(ds))[:4]
    ['A8', 'a_hv', 'a_hw', 'action_value']
    """
    day = {"A8": _num(float(ds.A8)), "points": _num(float(ds.points_total)),
           "years_to_blanching": _num(float(ds.years_to_blanching)), "verdict": ds.attrs["verdict"],
           "action_value": ds.attrs["action_value"], "limit_value": ds.attrs["limit_value"]}
    if ds.sizes["task"] == 1:
        one = _task(ds.isel(task=0))
        one.pop("partial_A8")
        return {**one, "task": str(ds.task.values[0]), **day}
    return {"tasks": [{"task": str(n), **_task(ds.isel(task=i))} for i, n in enumerate(ds.task.values)], **day}


def _run(argv) -> int:
    import json

    import numpy as np

    from .. import io
    from ..exposure import exposure
    from ..recording import Recording

    args = build_parser().parse_args(argv)
    durations = [d for d in args.duration.split(",")]
    if len(durations) != len(args.files):
        raise HarmonicError(f"--duration: give one per file ({len(args.files)}), got {len(durations)} "
                            f"({args.duration!r})")
    target = io.check_target(args.out, inputs=inputs_of(args)) if args.out else None
    plot_dir = Path(args.plot) if args.plot else None
    if plot_dir is not None and plot_dir.exists() and not plot_dir.is_dir():
        raise HarmonicError(f"--plot: {str(plot_dir)!r} is not a directory")
    if plot_dir is not None and not plot_dir.parent.is_dir():
        raise HarmonicError(f"--plot: directory {str(plot_dir.parent)!r} does not exist")
    columns = args.columns.split(",") if args.columns else None
    recs = [Recording.read(f, rate=args.rate, columns=columns, units=args.units, scale=args.scale,
                           allow_clipped=args.allow_clipped) for f in args.files]
    ds = exposure(recs, durations=durations, method=args.method, spectra=plot_dir is not None or target is not None,
                  running=args.running)
    if not np.all(np.isfinite(ds.a_hv.values)) or not math.isfinite(float(ds.A8)):
        raise HarmonicError("the assessment produced a value that is not finite (a recording with infinite values?)")
    if target is not None:
        io.write(ds, target)
    if plot_dir is not None:
        from ..plot.exposure import figures_of_exposure

        plot_dir.mkdir(exist_ok=True)
        figures_of_exposure(ds, plot_dir)
    if args.json:
        print(json.dumps(as_json(ds), indent=2))
    else:
        print(table(ds))
        if target is not None:
            print(f"wrote {target} (NetCDF; read with harmonic.io.read)")
        if plot_dir is not None:
            print(f"wrote figures to {plot_dir}/")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``harmonic exposure``; 0 on success, 2 on a user mistake (one line on stderr)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    return guard(lambda: _run(argv), oserror=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


# ----------------------------------------------------------------------------- harmonic respond --recording
def recording_variants(text: str, axes) -> object:
    """The models of ``harmonic respond --recording``: ``x=MODEL,y=MODEL,...``, or ``all`` (ISO 10068 per axis).

    A single-axis recording takes ``--variants`` as it is.

    Examples
    --------
    >>> recording_variants("all", ("x", "y", "z"))
    {'x': 'iso10068-x', 'y': 'iso10068-y', 'z': 'iso10068-z'}
    >>> recording_variants("z=dong2007-v3", ("x", "y", "z"))
    {'z': 'dong2007-v3'}
    """
    if len(axes) == 1:
        return text
    if text == "all":
        bad = [a for a in axes if a not in ("x", "y", "z")]
        if bad:
            raise HarmonicError(f"--variants: axis {bad[0]!r} has no ISO 10068 model; give AXIS=MODEL pairs")
        return {a: f"iso10068-{a}" for a in axes}
    out = {}
    for part in text.split(","):
        axis, eq, model = part.partition("=")
        if not eq or not axis.strip() or not model.strip():
            raise HarmonicError(f"--variants: a {len(axes)}-axis recording needs AXIS=MODEL pairs "
                                f"(e.g. x=iso10068-x,y=iso10068-y,z=iso10068-z), got {part!r}")
        out[axis.strip()] = model.strip()
    return out


def respond_recording(args, target) -> int:
    """``harmonic respond --recording FILE [--as periodic|random] [--fmax HZ]``: run, print, write."""
    import numpy as np

    from .. import io
    from ..recording import Recording
    from ..respond import respond

    rec = Recording.read(args.recording)
    variants = recording_variants(args.variants, rec.axes)
    if isinstance(variants, dict) and target.suffix.lower() == ".csv":
        raise HarmonicError("--out: a tri-axial response (axis dimension) is written as .nc, not .csv")
    ds = respond(variants, rec, as_=args.as_, fmax=args.fmax, tool_mass=args.tool_mass)
    values = [ds.a_hw, ds.input_power, ds.absorbed_segment]
    if not all(np.isfinite(v.values[np.isfinite(v.values) | np.isinf(v.values)]).all() for v in values):
        raise HarmonicError("the response is not finite")
    io.write(ds, target)
    segs = [str(s) for s in ds.segment.values]
    print(f"{rec.name}: {rec.shape[0]} axes, {rec.duration:g} s at {rec.rate:g} Hz, read as "
          f"{ds.attrs['recording_reading']} (to {ds.attrs['recording_fmax']:g} Hz), tool mass {args.tool_mass:g} kg")
    print(f"  {'axis':<6}{'model':<16}{'a_hw [m/s^2]':>13}{'input [W]':>11}" + "".join(f"{s[:18]:>20}" for s in segs))
    if "axis" in ds.dims:
        for a in ds.axis.values:
            one = ds.sel(axis=a)
            seg = one.absorbed_segment.values.ravel()
            print(f"  {str(a):<6}{str(one.axis_variant.item()):<16}{one.a_hw.item():>13.4g}{one.input_power.item():>11.4g}"
                  + "".join(f"{v:>20.4g}" for v in seg))
        seg = ds.absorbed_segment_total.values.ravel()
        print(f"  {'x+y+z':<6}{'a_hv':<16}{ds.a_hv.item():>13.4g}{ds.input_power_total.item():>11.4g}"
              + "".join(f"{v:>20.4g}" for v in seg))
    else:
        for i, v in enumerate(ds.variant.values):
            one = ds.isel(variant=i)
            seg = one.absorbed_segment.values.ravel()
            print(f"  {rec.axes[0]:<6}{str(v):<16}{one.a_hw.item():>13.4g}{one.input_power.item():>11.4g}"
                  + "".join(f"{x:>20.4g}" for x in seg))
    print(f"wrote {target}")
    return 0
