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

HELP = "PNG figures of a saved sweep or responses file (.nc)"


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
               "  harmonic plot responses.nc                # impedance.png, apparent-mass.png, absorbed-segments.png\n"
               "  harmonic plot sweep.nc --out figs/",
        formatter_class=FORMAT)
    p.add_argument("file", metavar="FILE.nc", help="a file written by 'harmonic sweep' or 'harmonic responses'")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="directory for the PNG files (default: <FILE>-figures next to FILE)")
    add_quiet(p)
    return p


def run(args) -> int:
    """Run a parsed ``harmonic plot``; return 0."""
    from pathlib import Path

    from .. import io
    from ..plot.sweep import check_sweep, figures_of_sweep

    ds = io.read(args.file)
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
