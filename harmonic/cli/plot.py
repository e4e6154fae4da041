"""``harmonic plot``: PNG figures of a file written by ``harmonic sweep``, ``responses`` or ``respond``.

The kind of file (its ``kind`` attribute) chooses the figures; they go to
``<FILE>-figures`` next to the file unless ``--out`` says otherwise, and a
partial set is removed if the command stops.

Examples
--------
>>> from harmonic.cli import build_parser
>>> build_parser().parse_args(["plot", "sweep.nc"]).out is None
True
"""

from __future__ import annotations

import sys

from ..errors import HarmonicError
from .options import FORMAT, add_quiet, bar_wanted

__all__ = ["add_parser", "run"]

HELP = "PNG figures of any file harmonic writes (.nc: sweep, responses, respond, study, Monte Carlo)"


def add_parser(sub):
    """Add ``plot`` to the subparsers ``sub`` of ``harmonic``; return its parser."""
    p = sub.add_parser(
        "plot", help=HELP,
        description="Draw PNG figures from a sweep file written by 'harmonic sweep': the RMS power of each "
                    "kind per point and variant, the total power per variant and the share of each point vs "
                    "frequency (log axes; the ISO 10068 validity range 10-500 Hz marked); or from a file of "
                    "'harmonic responses': impedance and apparent mass (modulus, phase), absorbed power per "
                    "body segment.",
        epilog="examples:\n"
               "  harmonic plot sweep.nc                    # figures in sweep-figures/\n"
               "  harmonic plot responses.nc                # power.png, transmissibility.png, impedance.png, ...\n"
               "  harmonic plot respond.nc                  # power.png (absorbed per segment), distribution.png, ...\n"
               "  harmonic plot study.nc --select tool_mass=2   # a study or Monte Carlo file at one value\n"
               "  harmonic plot sweep.nc --out figs/",
        formatter_class=FORMAT)
    p.add_argument("file", metavar="FILE.nc", help="a file written by harmonic: sweep, responses, respond, study "
                                                   "or Monte Carlo")
    p.add_argument("--select", action="append", default=[], metavar="DIM=VALUE",
                   help="draw a study or Monte Carlo file at one value of its extra dimension (repeatable; "
                        "default: the first value of each, said on the output)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="directory for the PNG files (default: <FILE>-figures next to FILE)")
    add_quiet(p)
    return p


#: The variables of a sweep drawn from a study or Monte Carlo file.
_SWEEP_VARS = ("inertia", "loss", "elasticity", "total", "share", "displacement", "force_amplitude")


def _selected(ds, select, *, name: str):
    """``ds`` at the ``--select DIM=VALUE`` values; a study or Monte Carlo file at the first value of the rest."""
    ds = _select_values(ds, select)
    if ds.attrs.get("kind") in ("study", "montecarlo") or ("sample" in ds.dims):
        ds = ds[[v for v in _SWEEP_VARS if v in ds.data_vars]]
        for dim in [d for d in ds.dims if d not in ("variant", "frequency", "point")]:
            first = ds[dim].values[0] if dim in ds.coords else 0
            print(f"{name}: drawn at {dim} = {first} (first of {ds.sizes[dim]}; choose with --select "
                  f"{dim}=VALUE)")
            ds = ds.isel({dim: 0})
        ds = ds.drop_vars([c for c in ds.coords if c not in ds.dims and not set(ds[c].dims) <=
                           {"variant", "frequency", "point"}])
    return ds


def _select_values(ds, select):
    """``ds`` at the ``--select DIM=VALUE`` values (a label, or a number equal to one)."""
    import numpy as np

    for text in select:
        dim, sep, value = text.partition("=")
        dim = dim.strip()
        if not sep or dim not in ds.dims:
            raise HarmonicError(f"--select: expected DIM=VALUE with DIM one of {', '.join(map(str, ds.dims))}, "
                                f"got {text!r}")
        labels = ds[dim].values if dim in ds.coords else np.arange(ds.sizes[dim])
        hit = [i for i, x in enumerate(labels) if str(x) == value.strip() or
               (np.asarray(labels).dtype.kind in "fiu" and _same_number(x, value))]
        if not hit:
            shown = ", ".join(f"{x:g}" if isinstance(x, (float, np.floating)) else str(x) for x in labels[:8])
            raise HarmonicError(f"--select: {dim} has no value {value.strip()!r} (values: {shown}"
                                f"{', ...' if len(labels) > 8 else ''})")
        ds = ds.isel({dim: hit[0]})
    return ds


def _distribution(ds, args) -> int:
    """``total-quantiles.png`` of a Monte Carlo file (median and 5-95 % band per variant); ``--select sample=N`` draws one sample."""
    from pathlib import Path

    from ..plot.common import write_figures
    from ..plot.sweep import plot_total_quantiles

    if args.select:
        raise HarmonicError(f"--select: a Monte Carlo file is drawn over its samples, or at one with --select "
                            f"sample=N; got {args.select[0]!r}")
    out = Path(args.out) if args.out else Path(args.file).with_name(Path(args.file).stem + "-figures")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise HarmonicError(f"--out: cannot create directory {str(out)!r}: {e.strerror or e}") from None
    paths = write_figures(out, [("total-quantiles.png", [lambda ax: plot_total_quantiles(ds, ax=ax)])],
                          panel=(9, 5))
    print(f"wrote {len(paths)} figure to {out}/ (one sample's figures: --select sample=N):")
    for p in paths:
        print(f"  {p.name}")
    return 0


def _quantities(ds, args) -> int:
    """The figures of a study or Monte Carlo file over any quantity (:func:`harmonic.plot.study.figures_of_study`)."""
    from pathlib import Path

    from ..plot.study import figures_of_study

    ds = _select_values(ds, args.select)                 # --select DIM=VALUE: that value (the rest: lines, panels)
    out = Path(args.out) if args.out else Path(args.file).with_name(Path(args.file).stem + "-figures")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise HarmonicError(f"--out: cannot create directory {str(out)!r}: {e.strerror or e}") from None
    paths = figures_of_study(ds, out)
    print(f"wrote {len(paths)} figures to {out}/:")
    for p in paths:
        print(f"  {p.name}")
    return 0


def _same_number(x, text: str) -> bool:
    try:
        return float(x) == float(text)
    except ValueError:
        return False


def run(args) -> int:
    """Run a parsed ``harmonic plot``; return 0."""
    from pathlib import Path

    from .. import io
    from ..plot.sweep import check_sweep, figures_of_sweep

    raw = io.read(args.file)
    from ..plot.study import quantity_variables

    if raw.attrs.get("kind") in ("study", "montecarlo") and quantity_variables(raw):
        return _quantities(raw, args)                     # a study of input/absorbed power, a_hw, impedance, ...
    if "sample" in raw.dims and not any(t.partition("=")[0].strip() == "sample" for t in args.select):
        return _distribution(raw, args)                   # a Monte Carlo file: the distribution over the samples
    ds = _selected(raw, args.select, name=f"file {args.file!r}")
    kind = ds.attrs.get("kind")
    if kind == "responses":                               # a file of 'harmonic responses' (harmonic.plot.responses)
        from ..plot.responses import check_responses as check, figures_of_responses as figures
    elif kind == "respond":                               # a file of 'harmonic respond' (harmonic.plot.respond)
        from ..plot.respond import check_respond as check, figures_of_respond as figures
    else:                                                 # a sweep: figures drawn one by one, with a bar
        check, figures = check_sweep, figures_of_sweep
    check(ds, name=f"file {args.file!r}")
    out = Path(args.out) if args.out else Path(args.file).with_name(Path(args.file).stem + "-figures")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise HarmonicError(f"--out: cannot create directory {str(out)!r}: {e.strerror or e}") from None
    bar = None
    if bar_wanted(args):
        from tqdm.auto import tqdm

        bar = tqdm(total=5, unit="figure", desc="plot", delay=2.0, leave=False, file=sys.stderr)
    try:
        progress = None if bar is None else (lambda: bar.update(1))
        paths = figures(ds, out, progress=progress) if figures is figures_of_sweep else figures(ds, out)
    except BaseException:
        if created:
            try:
                out.rmdir()          # figures_of_sweep removed its partial files; drop the empty directory
            except OSError:
                pass
        raise
    finally:
        if bar is not None:
            bar.close()
    print(f"wrote {len(paths)} figures to {out}/:")
    for p in paths:
        print(f"  {p.name}")
    return 0
