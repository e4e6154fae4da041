"""``harmonic compare``: the paper's comparison of the variants with the reference model, as tables or JSON.

IP per kind of power (eq. 4.1), IG of the total (eq. 4.8), the relative error
``|IG - 100|`` (Table 5) and the share of each body segment (eq. 4.9, Fig. 5), of
a sweep computed here or read from a file of ``harmonic sweep``.

Examples
--------
>>> from harmonic.cli import build_parser
>>> build_parser().parse_args(["compare", "--window", "300"]).reference
'iso10068-z'
"""

from __future__ import annotations

import json
import math

from ..errors import HarmonicError
from .options import FORMAT, add_model_options, excitation_text, mass_text, measure_text, number, warn_window
from .sweep import resolve, swept

__all__ = ["add_parser", "run", "compare_text", "compare_summary", "SUMMARY_ABOVE"]

HELP = "the paper's comparison: IP per kind, IG, |IG - 100| (Table 5), segment shares"

_PAPER_F = (16.0, 30.0, 60.0, 90.0)

#: Above this many frequencies ``harmonic compare`` prints a summary table unless ``--all``.
SUMMARY_ABOVE = 8


def add_parser(sub):
    """Add ``compare`` to the subparsers ``sub`` of ``harmonic``; return its parser."""
    p = sub.add_parser(
        "compare", help=HELP,
        description="Compare the variants with the reference model the way the paper does (section 4): IP "
                    "per kind of power (eq. 4.1), IG of the total (eq. 4.8), the relative error |IG - 100| "
                    "(Table 5) and the share of each body segment (eq. 4.9, Fig. 5; Dong's z3 + z4 summed).",
        epilog="examples:\n"
               "  harmonic compare                          # steady state at 16 30 60 90 Hz\n"
               "  harmonic compare --window 300             # the paper's 300 s from rest: Table 5\n"
               "  harmonic compare --frequencies 100 250 --json\n"
               "  harmonic compare sweep.nc                 # a saved sweep: a summary table per variant\n"
               "  harmonic compare sweep.nc --all           # ... every table at every frequency",
        formatter_class=FORMAT)
    p.add_argument("file", nargs="?", default=None, metavar="FILE.nc",
                   help="compare a sweep saved by 'harmonic sweep' instead of computing one (its variants, "
                        "measure, force and tool mass; --frequencies selects some of its frequencies)")
    add_model_options(p)
    p.add_argument("--frequencies", type=number("--frequencies"), nargs="+", default=None,
                   metavar="HZ", help="frequencies [Hz] (default: the paper's 16 30 60 90, or all those of FILE)")
    p.add_argument("--reference", default="iso10068-z", metavar="NAME",
                   help="reference model (default: iso10068-z, the paper's)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.add_argument("--all", action="store_true",
                   help=f"print every table at every frequency (the default for up to {SUMMARY_ABOVE} "
                        "frequencies; above, a summary table per variant)")
    return p


def _compare(args):
    import numpy as np

    from ..compare import compare

    if args.file is not None:
        from .. import io

        given = [o for o, v in (("--variants", args.variants != "all"), ("--window", args.window is not None),
                                ("--force", args.force != 200.0), ("--tool-mass", args.tool_mass is not None))
                 if v]
        if given:
            raise HarmonicError(f"{given[0]} does not apply to a saved sweep ({args.file!r} has its own)")
        ds = io.read(args.file)
        io.check_sweep(ds, name=f"file {args.file!r}")
        if args.frequencies is not None:
            have = ds.frequency.values
            missing = [x for x in args.frequencies if not np.any(have == x)]
            if missing:
                raise HarmonicError(f"--frequencies: {missing[0]:g} Hz is not in {args.file!r} "
                                    f"({have.size} frequencies, {have.min():g}-{have.max():g} Hz)")
            ds = ds.sel(frequency=list(args.frequencies))
        return compare(ds, reference=args.reference)
    f = np.asarray(args.frequencies if args.frequencies is not None else _PAPER_F, dtype=float)
    warn_window(args.window, f)
    return compare(swept(args, resolve(args), f), reference=args.reference)


def _json_value(x):
    x = float(x)
    return None if math.isnan(x) else round(x, 6)


def _compare_json(c) -> dict:
    out = {
        "reference": c.attrs["reference"],
        "measure": c.attrs.get("measure"),
        "window_s": c.attrs.get("window"),
        "force_N": c.attrs.get("force_amplitude"),
        "tool_mass_kg": c.attrs.get("tool_mass"),
        "frequency_Hz": [float(f) for f in c.frequency.values],
        "units": "%",
        "variants": {},
    }
    for v in c.variant.values:
        one = c.sel(variant=v)
        out["variants"][str(v)] = {
            "ip": {str(k): [_json_value(x) for x in one.ip.sel(kind=k).values] for k in c.kind.values},
            "ig": [_json_value(x) for x in one.ig.values],
            "relative_error": [_json_value(x) for x in one.relative_error.values],
            "segment_share": {str(s): [_json_value(x) for x in one.segment_share.sel(segment=s).values]
                              for s in c.segment.values},
        }
    return out


def _table(title: str, header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = lambda cells: "  ".join(  # noqa: E731
        c.ljust(w) if i == 0 or (i == 1 and len(header) > 5 and not c[:1].isdigit()) else c.rjust(w)
        for i, (c, w) in enumerate(zip(cells, widths)))
    return "\n".join([title, line(header), *(line(r) for r in rows)])


def _compared(c) -> list[str]:
    """The variants of a comparison other than its reference; a one-line HarmonicError if there are none."""
    ref = c.attrs["reference"]
    variants = [str(v) for v in c.variant.values if str(v) != ref]
    if not variants:
        raise HarmonicError(f"compare: nothing to compare: give at least one variant other than the reference "
                            f"{ref!r}")
    return variants


def compare_text(c) -> str:
    """The comparison Dataset ``c`` (from :func:`harmonic.compare`) as readable plain-text tables.

    Examples
    --------
    >>> import harmonic
    >>> text = compare_text(harmonic.compare(harmonic.sweep("all", [16.0], window=300.0)))
    >>> print(text.split("(Table 5)")[1].splitlines()[3])
    dong2007-v2    2.1

    Raises :class:`HarmonicError` when ``c`` has no variant besides the reference.
    """
    ref = c.attrs["reference"]
    freqs = [f"{f:g} Hz" for f in c.frequency.values]
    variants = _compared(c)
    fmt = lambda x: ("-" if math.isnan(float(x)) else  # noqa: E731
                     f"{float(x):.2f}" if abs(float(x)) < 1 else f"{float(x):.1f}")
    parts = [_header(c)]
    rows = [[str(k), v, *map(fmt, c.ip.sel(kind=k, variant=v).values)] for k in c.kind.values for v in variants]
    parts.append(_table("IP: power of each kind relative to the reference (eq. 4.1)", ["kind", "variant", *freqs],
                        rows))
    rows = [[v, *map(fmt, c.ig.sel(variant=v).values)] for v in variants]
    parts.append(_table("IG: total power relative to the reference (eq. 4.8)", ["variant", *freqs], rows))
    rows = [[v, *map(fmt, c.relative_error.sel(variant=v).values)] for v in variants]
    parts.append(_table("Relative error |IG - 100| (Table 5)", ["variant", *freqs], rows))
    rows = [[str(s), str(v), *map(fmt, c.segment_share.sel(segment=s, variant=v).values)]
            for s in c.segment.values for v in c.variant.values]
    parts.append(_table("Share of the total power on each body segment (eq. 4.9, Fig. 5)",
                        ["segment", "variant", *freqs], rows))
    return "\n\n".join(parts)


def _header(c) -> str:
    return (f"Comparison with {c.attrs['reference']} ({measure_text(c)}, {excitation_text(c)}, {mass_text(c)}); "
            "all values in %")


def compare_summary(c) -> str:
    """A summary of the comparison ``c`` over many frequencies: one row per variant, a few columns.

    Per variant: the median and the largest relative error ``|IG - 100|`` (Table 5)
    and the frequency of the largest, the range of IG (eq. 4.8) and the median share
    of each body segment over the frequencies (eq. 4.9).

    Examples
    --------
    >>> import numpy as np, harmonic
    >>> text = compare_summary(harmonic.compare(harmonic.sweep("all", np.geomspace(10, 500, 20))))
    >>> print(text.splitlines()[1])
    20 frequencies, 10-500 Hz (every table at every frequency: --all, or --json)
    """
    import numpy as np

    f = c.frequency.values
    fmt = lambda x: "-" if math.isnan(float(x)) else f"{float(x):.1f}"  # noqa: E731
    segs = [str(s) for s in c.segment.values]
    rows = []
    for v in _compared(c):
        err = c.relative_error.sel(variant=v).values
        ig = c.ig.sel(variant=v).values
        i = int(np.nanargmax(err)) if np.isfinite(err).any() else 0
        share = [np.nanmedian(c.segment_share.sel(variant=v, segment=s).values)
                 if np.isfinite(c.segment_share.sel(variant=v, segment=s).values).any() else float("nan")
                 for s in segs]
        rows.append([v, fmt(np.nanmedian(err)), fmt(err[i]), f"{f[i]:.4g}", fmt(np.nanmin(ig)), fmt(np.nanmax(ig)),
                     " / ".join(map(fmt, share))])
    table = _table("Per variant over the frequencies",
                   ["variant", "median |IG-100|", "max |IG-100|", "at [Hz]", "IG min", "IG max",
                    "median share: " + " / ".join(segs)], rows)
    return "\n".join([_header(c), f"{f.size} frequencies, {f.min():g}-{f.max():g} Hz (every table at every "
                                   "frequency: --all, or --json)", "", table])


def run(args) -> int:
    """Run a parsed ``harmonic compare``; return 0."""
    from ..io.contents import printable

    c = _compare(args)
    c = c.assign_coords(variant=[printable(v) for v in c.variant.values])     # no terminal escapes from a file
    _compared(c)
    if args.json:
        print(json.dumps(_compare_json(c), indent=2))
    elif args.all or c.sizes["frequency"] <= SUMMARY_ABOVE:
        print(compare_text(c))
    else:
        print(compare_summary(c))
    return 0
