"""The ``harmonic`` command line.

``main(argv)`` parses ``argv`` (default ``sys.argv[1:]``), runs one command and
returns its exit status, so it can be called in process (tests) as well as by the
``harmonic`` console script. Commands:

- ``models``: the catalog of built-in models;
- ``sweep``: RMS powers over frequency and variants, written to ``.nc`` or ``.csv``;
- ``compare``: the paper's comparison (IP, IG, Table 5, segment shares);
- ``plot``: PNG figures of a saved sweep;
- ``reproduce``: the paper reproduction report;
- ``validate``, ``study``, ``bench``: delegated unchanged to
  ``validation.cli.main``, ``harmonic.studycli.main`` and ``validation.benchmark.main``.

A user mistake (unknown variant, bad number, frequency <= 0, malformed model
file, unwritable output) prints one line ``harmonic: error: ...`` on stderr and
returns 2. Only argparse is imported at module level, so ``harmonic --help``
is fast; numpy, matplotlib and the solver load inside the commands.

Examples
--------
>>> main(["sweep", "--frequencies", "0"])
2
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from .errors import HarmonicError

__all__ = ["main", "build_parser", "compare_text", "DELEGATES", "Interrupted", "WINDOW_ACCURACY"]

#: Commands handed over unchanged to another module's ``main(argv)``: (module, one-line help).
DELEGATES = {
    "validate": ("validation.cli", "time-domain cross-check of the closed forms (delegates to validation.cli)"),
    "study": ("harmonic.studycli", "parameter and design studies (delegates to harmonic.studycli)"),
    "bench": ("validation.benchmark", "performance benchmarks (delegates to validation.benchmark)"),
    "responses": ("harmonic.responsescli", "impedance, apparent mass, transmissibility, absorbed power (to .nc/.csv)"),
    "impedance": ("harmonic.impedancecli", "driving-point impedance per variant, 10-500 Hz third octaves"),
    "respond": ("harmonic.respondcli", "response to pulse trains, random bands, excitation files"),
    "fit": ("harmonic.fitcli", "fit model parameters to measured impedance/transmissibility (CSV) -> model file"),
}

_PAPER_F = (16.0, 30.0, 60.0, 90.0)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr, ``harmonic: error: ...``, exit status 2."""

    def error(self, message):  # noqa: D102 (argparse API)
        print(f"harmonic: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


def _number(name: str, *, allow_zero: bool = False):
    """argparse type: a finite float > 0 (or >= 0), the error naming the option."""

    def convert(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
            raise argparse.ArgumentTypeError(f"must be {'>= 0' if allow_zero else '> 0'} and finite, got {text!r}")
        return x

    convert.__name__ = name
    return convert


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if n < 2:
        raise argparse.ArgumentTypeError(f"must be >= 2, got {text!r}")
    return n


_FORMAT = argparse.RawDescriptionHelpFormatter


def add_frequency_options(p) -> None:
    """The frequency options of ``harmonic sweep`` (and ``harmonic responses``); read by :func:`_frequency_grid`."""
    p.add_argument("--fmin", type=_number("--fmin"), default=None, metavar="HZ",
                   help="lowest frequency [Hz] (default: 1)")
    p.add_argument("--fmax", type=_number("--fmax"), default=None, metavar="HZ",
                   help="highest frequency [Hz] (default: 1000)")
    p.add_argument("--points", type=_count, default=None, metavar="N",
                   help="number of frequencies from fmin to fmax (default: 1000)")
    spacing = p.add_mutually_exclusive_group()
    spacing.add_argument("--log", dest="log", action="store_const", const=True, default=None,
                         help="log-spaced frequencies from fmin to fmax (the default)")
    spacing.add_argument("--linear", dest="log", action="store_const", const=False,
                         help="evenly spaced frequencies from fmin to fmax")
    p.add_argument("--frequencies", type=_number("--frequencies"), nargs="+", default=None, metavar="HZ",
                   help="explicit frequencies [Hz] instead of --fmin/--fmax/--points, e.g. 16 30 60 90")


def _add_model_options(p, *, variants_default: str = "all", acceleration: bool = False) -> None:
    p.add_argument("--variants", default=variants_default, metavar="LIST",
                   help="'all' (the paper's study: iso10068-z, dong2007-v1..v4) or a comma list of catalog "
                        f"names and .toml model files (default: {variants_default})")
    p.add_argument("--window", type=_number("--window"), default=None, metavar="T",
                   help="RMS over [0, T] s of the response from rest (the paper: 300); "
                        "default: steady state")
    if acceleration:                 # --force or --acceleration (harmonic.responsescli)
        from .responsescli import add_excitation_options

        add_excitation_options(p)
    else:
        p.add_argument("--force", type=_number("--force"), default=200.0, metavar="N",
                       help="amplitude F0 of the sine force on the drive point [N] (default: 200, the paper's)")
    p.add_argument("--tool-mass", type=_number("--tool-mass", allow_zero=True), default=None, metavar="KG",
                   help="tool mass on the drive point [kg] (default: 6, the paper's)")
    _add_quiet(p)


def _add_quiet(p) -> None:
    p.add_argument("--quiet", "-q", action="store_true",
                   help="no progress bar (bars show on a terminal only, for work that takes more than 2 s)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``harmonic`` (all commands; the delegated ones are listed for --help only).

    Examples
    --------
    >>> args = build_parser().parse_args(["sweep", "--frequencies", "16", "90", "--window", "300"])
    >>> args.command, args.frequencies, args.window, args.out
    ('sweep', [16.0, 90.0], 300.0, 'sweep.nc')
    """
    parser = _Parser(
        prog="harmonic",
        description="Closed-form harmonic response and RMS power distribution (inertia, loss, elasticity) "
                    "in hand-arm-tool vibration models (Dobry & Hermann 2015).",
        epilog="examples:\n"
               "  harmonic models\n"
               "  harmonic sweep --variants all            # 1-1000 Hz, writes sweep.nc\n"
               "  harmonic plot sweep.nc\n"
               "  harmonic compare --window 300            # the paper's Table 5\n"
               "  harmonic reproduce --out reports/\n"
               "\nRun 'harmonic COMMAND --help' for the options of a command.",
        formatter_class=_FORMAT,
    )
    from ._version import __version__

    parser.add_argument("--version", action="version", version=f"harmonic {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")

    sub.add_parser("models", help="list the built-in models (name, points, drive, source)",
                   description="List the catalog of built-in models.",
                   epilog="example:\n  harmonic models", formatter_class=_FORMAT)

    p = sub.add_parser(
        "sweep", help="RMS powers over frequency and variants, written to .nc or .csv",
        description="Sweep the RMS power of inertia, loss and elasticity at every point of the models over "
                    "frequency. Without options: the paper's study (iso10068-z and dong2007-v1..v4, force "
                    "200 N, tool mass 6 kg), steady state, 1000 log-spaced frequencies from 1 to 1000 Hz, "
                    "written to sweep.nc.",
        epilog="examples:\n"
               "  harmonic sweep --variants all\n"
               "  harmonic sweep --frequencies 16 30 60 90 --window 300 --out paper.csv\n"
               "  harmonic sweep --variants iso10068-z,my-model.toml --fmin 5 --fmax 500 --points 200\n"
               "  harmonic sweep --fmin 10 --fmax 100 --points 91 --linear --out linear.nc\n"
               "  harmonic sweep --variants iso10068-z --tool-mass 0 --acceleration 10   # prescribed handle motion",
        formatter_class=_FORMAT)
    _add_model_options(p, acceleration=True)
    add_frequency_options(p)
    p.add_argument("--out", default="sweep.nc", metavar="PATH",
                   help="output file; the suffix chooses the format: .nc (NetCDF, lossless) or .csv "
                        "(tidy table) (default: sweep.nc)")

    p = sub.add_parser(
        "compare", help="the paper's comparison: IP per kind, IG, |IG - 100| (Table 5), segment shares",
        description="Compare the variants with the reference model the way the paper does (section 4): IP "
                    "per kind of power (eq. 4.1), IG of the total (eq. 4.8), the relative error |IG - 100| "
                    "(Table 5) and the share of each body segment (eq. 4.9, Fig. 5; Dong's z3 + z4 summed).",
        epilog="examples:\n"
               "  harmonic compare                          # steady state at 16 30 60 90 Hz\n"
               "  harmonic compare --window 300             # the paper's 300 s from rest: Table 5\n"
               "  harmonic compare --frequencies 100 250 --json\n"
               "  harmonic compare sweep.nc                 # a saved sweep, at its own frequencies",
        formatter_class=_FORMAT)
    p.add_argument("file", nargs="?", default=None, metavar="FILE.nc",
                   help="compare a sweep saved by 'harmonic sweep' instead of computing one (its variants, "
                        "measure, force and tool mass; --frequencies selects some of its frequencies)")
    _add_model_options(p)
    p.add_argument("--frequencies", type=_number("--frequencies"), nargs="+", default=None,
                   metavar="HZ", help="frequencies [Hz] (default: the paper's 16 30 60 90, or all those of FILE)")
    p.add_argument("--reference", default="iso10068-z", metavar="NAME",
                   help="reference model (default: iso10068-z, the paper's)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")

    p = sub.add_parser(
        "plot", help="PNG figures of a saved sweep or responses file (.nc)",
        description="Draw PNG figures from a sweep file written by 'harmonic sweep': the RMS power of each "
                    "kind per point and variant, the total power per variant and the share of each point vs "
                    "frequency (log axes; the ISO 10068 validity range 10-500 Hz marked); or from a file of "
                    "'harmonic responses': impedance and apparent mass (modulus, phase), absorbed power per "
                    "body segment.",
        epilog="examples:\n"
               "  harmonic plot sweep.nc                    # figures in sweep-figures/\n"
               "  harmonic plot responses.nc                # impedance.png, apparent-mass.png, absorbed-segments.png\n"
               "  harmonic plot sweep.nc --out figs/",
        formatter_class=_FORMAT)
    p.add_argument("file", metavar="FILE.nc", help="a file written by 'harmonic sweep' or 'harmonic responses'")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="directory for the PNG files (default: <FILE>-figures next to FILE)")
    _add_quiet(p)

    p = sub.add_parser(
        "reproduce", help="regenerate the paper reproduction report (markdown + figures)",
        description="Regenerate the paper reproduction report: Tables 4 and 5 (paper vs 300 s window vs "
                    "steady state), Fig. 3-5 redrawn, the ranges stated in section 4, dense sweeps to 1 kHz.",
        epilog="example:\n  harmonic reproduce --out reports/", formatter_class=_FORMAT)
    p.add_argument("--out", default="reports", metavar="DIR",
                   help="directory of paper-reproduction.md; figures go to DIR/figures (default: reports)")

    for name, (module, text) in DELEGATES.items():
        sub.add_parser(name, help=text, add_help=False,
                       description=f"All arguments are passed to {module}.main; "
                                   f"see 'harmonic {name} --help'.")
    return parser


# ----------------------------------------------------------------------------- commands
def _cmd_models(args) -> int:
    from .catalog import PAPER, load, names

    rows = [(name, load(name)) for name in names()]
    width = max(len(n) for n, _ in rows)
    print(f"{'name':<{width}}  points  drive  model")
    for name, m in rows:
        star = " *" if name in PAPER else ""
        print(f"{name:<{width}}  {m.n:>6}  {m.drive:<5}  {m.name}{star}")
        print(f"{'':<{width}}  source: {m.source}")
    print("* in the paper's study (--variants all)")
    return 0


def _frequency_grid(args, models=None):
    """The frequencies of a sweep command and how they were made; sized before they are allocated."""
    import numpy as np

    from .sweep import check_size

    ranged = [o for o, v in (("--fmin", args.fmin), ("--fmax", args.fmax), ("--points", args.points))
              if v is not None]
    if args.frequencies is not None:
        if ranged:
            raise HarmonicError(f"give either --frequencies or --fmin/--fmax/--points, not both ({ranged[0]})")
        if args.log is not None:
            raise HarmonicError(f"{'--log' if args.log else '--linear'} spaces --fmin/--fmax/--points; it does "
                                "not apply to --frequencies")
        return np.asarray(args.frequencies, dtype=float), "as given"
    fmin = 1.0 if args.fmin is None else args.fmin
    fmax = 1000.0 if args.fmax is None else args.fmax
    n = 1000 if args.points is None else args.points
    log = args.log is not False
    if fmin >= fmax:
        raise HarmonicError(f"--fmin must be below --fmax, got {fmin:g} Hz and {fmax:g} Hz")
    if models is not None:
        check_size(models, n, window=args.window, copies=2.0)       # before the grid itself is allocated
    grid = np.geomspace(fmin, fmax, n) if log else np.linspace(fmin, fmax, n)
    return grid, f"{fmin:g}-{fmax:g} Hz, {'log' if log else 'linear'}"


def _measure(ds) -> str:
    if ds.attrs.get("measure") == "window":
        return f"RMS over {float(ds.attrs['window']):g} s from rest"
    return "steady state"


def _mass_text(ds) -> str:
    mass = ds.attrs.get("tool_mass")
    if isinstance(mass, (list, tuple)) or getattr(mass, "ndim", 0):
        return "tool mass " + "/".join(f"{float(x):g}" for x in list(mass)) + " kg"
    return f"tool mass {float(mass):g} kg"


#: Below this T * f the window measure loses relative accuracy (README, "What it computes").
WINDOW_ACCURACY = 1e-3


def _warn_window(window, f) -> None:
    if window is None:
        return
    low = float(min(f)) * window
    if low < WINDOW_ACCURACY:
        print(f"harmonic: warning: --window {window:g} s is {low:.3g} periods at {float(min(f)):g} Hz, below "
              f"the {WINDOW_ACCURACY:g} periods where the window measure keeps its relative accuracy",
              file=sys.stderr)


def _bar_wanted(args) -> bool:
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


#: Seconds per (variant, frequency), measured on the development machine, to decide when a bar is worth it.
_COST = {"steady": 1.5e-6, "window": 2e-5}

#: Fewest frequencies in one piece of a steady sweep shown with a bar (each piece pays the kernel's fixed cost).
_MIN_PIECE = 50_000


def _swept(args, models, f):
    """``sweep(models, f)``, in pieces with a tqdm bar on stderr when it may take more than about 2 s."""
    import numpy as np

    from .sweep import sweep

    kw = dict(force=args.force, tool_mass=args.tool_mass, window=args.window,
              acceleration=getattr(args, "acceleration", None))
    per = _COST["steady" if args.window is None else "window"] * len(models)
    pieces = int(min(f.size * per / 0.5, 50))          # about half a second each
    if args.window is None:
        pieces = min(pieces, f.size // _MIN_PIECE)         # each piece big enough for the compiled kernel
    if not _bar_wanted(args) or f.size * per < 2.0 or pieces < 2:
        return sweep(models, f, **kw)
    import xarray as xr
    from tqdm.auto import tqdm

    parts = []
    with tqdm(total=int(f.size), unit="Hz", desc="sweep", leave=False, file=sys.stderr) as bar:
        for chunk in np.array_split(f, pieces):
            parts.append(sweep(models, chunk, **kw))
            bar.update(chunk.size)
    return xr.concat(parts, dim="frequency", data_vars="minimal", coords="minimal", compat="override",
                     combine_attrs="override")


def _resolve(args):
    from .sweep import resolve_variants

    return resolve_variants(args.variants, tool_mass=args.tool_mass)


def _cmd_sweep(args) -> int:

    import numpy as np

    from . import io

    target = io.check_target(args.out)
    models = _resolve(args)
    f, how = _frequency_grid(args, models)
    _warn_window(args.window, f)
    ds = _swept(args, models, f)
    exc = (f"F0 = {ds.attrs['force_amplitude']:g} N" if args.acceleration is None else
           f"prescribed acceleration {args.acceleration:g} m/s^2")
    print(f"swept {ds.sizes['variant']} variants x {f.size} frequencies ({how}), {_measure(ds)}, "
          f"{exc}, {_mass_text(ds)}")
    width = max(8, *(len(str(v)) for v in ds.variant.values))
    freq = ds.frequency.values
    print(f"{'variant':<{width}}  {'peak total RMS power [W]':>24}  {'at [Hz]':>8}")
    for v in ds.variant.values:
        total = ds.total.sel(variant=v).values
        i = int(np.nanargmax(total))
        print(f"{str(v):<{width}}  {total[i]:>24.4g}  {freq[i]:>8.4g}")
    kind = {".nc": "NetCDF; read with harmonic.io.read or xarray.open_dataset", ".csv": "CSV, tidy long form",
            ".zarr": "Zarr store; read with harmonic.io.read or xarray.open_zarr"}[target.suffix.lower()]
    sys.stdout.flush()
    before = _identity(target)
    try:
        io.write(ds, target, progress=_bar_wanted(args))
        _hold_signals()               # the file is in place: what remains is to say so, and exit 0
    except KeyboardInterrupt as e:
        if not (getattr(e, "harmonic_written", None) or _identity(target) not in (before, None)):
            raise
        _hold_signals()
    print(f"wrote {target} ({kind})")
    return 0


def _identity(path):
    """(inode, device, mtime) of ``path``, None if it does not exist: tells whether a rename replaced it."""
    import os

    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_ino, st.st_dev, st.st_mtime_ns


_HELD = []


def _hold_signals() -> None:
    """Block SIGINT and SIGTERM for the rest of the command (its output is complete; see :func:`main`)."""
    import signal

    if hasattr(signal, "pthread_sigmask") and not _HELD:
        _HELD.append(signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM}))


def _compare(args):
    import numpy as np

    from .compare import compare

    if args.file is not None:
        from . import io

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
    _warn_window(args.window, f)
    return compare(_swept(args, _resolve(args), f), reference=args.reference)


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
    parts = [f"Comparison with {ref} ({_measure(c)}, F0 = {c.attrs['force_amplitude']:g} N, "
             f"{_mass_text(c)}); all values in %"]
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


def _cmd_compare(args) -> int:
    c = _compare(args)
    _compared(c)
    if args.json:
        print(json.dumps(_compare_json(c), indent=2))
    else:
        print(compare_text(c))
    return 0


def _cmd_plot(args) -> int:
    from pathlib import Path

    from . import io
    from .plot import check_sweep, figures_of_sweep

    ds = io.read(args.file)
    kind = ds.attrs.get("kind")
    if kind == "responses":                               # a file of 'harmonic responses' (harmonic.responseplot)
        from .responseplot import check_responses as check, figures_of_responses as figures
    elif kind == "respond":                               # a file of 'harmonic respond' (harmonic.respondplot)
        from .respondplot import check_respond as check, figures_of_respond as figures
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
    if _bar_wanted(args):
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


def _cmd_reproduce(args) -> int:
    from .report import reproduce

    path = reproduce(args.out, progress=lambda text: print(text, flush=True))
    print(f"wrote {path}")
    return 0


def _delegate(name: str, argv: list[str]) -> int:
    import importlib

    module_name = DELEGATES[name][0]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        if e.name and module_name.startswith(e.name):
            print(f"harmonic: error: 'harmonic {name}' is not available: module {module_name} is not installed",
                  file=sys.stderr)
            return 2
        raise
    run = getattr(module, "main", None)
    if run is None:
        print(f"harmonic: error: 'harmonic {name}' is not available: {module_name} has no main()",
              file=sys.stderr)
        return 2
    code = run(list(argv))
    return int(code or 0)


_COMMANDS = {"models": _cmd_models, "sweep": _cmd_sweep, "compare": _cmd_compare, "plot": _cmd_plot,
             "reproduce": _cmd_reproduce}


def _exit_code(e: SystemExit) -> int:
    if e.code is None:
        return 0
    if isinstance(e.code, int):
        return e.code
    print(e.code, file=sys.stderr)
    return 1


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM in a command: the work stops, temporary files are removed, the old output stays."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum, frame):
    raise Interrupted(signum)


#: Exit status after a signal: 128 + its number (SIGINT 130, SIGTERM 143), as a shell reports it.
def _signal_status(e: KeyboardInterrupt) -> tuple[int, str]:
    import signal

    signum = getattr(e, "signum", signal.SIGINT)
    return 128 + int(signum), signal.Signals(signum).name


def _lazy_dask_checks() -> None:
    """In the command's own process, let xarray answer its dask checks without importing dask (:mod:`harmonic._xarray`).

    Only the ``harmonic`` command does this (its process is its own); ``import
    harmonic`` leaves xarray as it is for library users.
    """
    from . import _xarray  # noqa: F401  (importing it wraps the checks)


def main(argv: list[str] | None = None) -> int:
    """Run the ``harmonic`` command line on ``argv`` (default ``sys.argv[1:]``); return the exit status.

    Exit status: 0 on success; 2 on a user mistake (one line ``harmonic: error: ...``
    on stderr, no traceback), and when no command is given (the help goes to
    stderr); 130 after SIGINT (Ctrl-C) and 143 after SIGTERM, with one line
    ``harmonic: interrupted (SIGINT)``: the work stops, temporary files are removed
    and an output file being written is left as it was. A command whose output
    file was complete before the signal exits 0. Called with ``argv=None`` (the
    console script), a signal that arrives after the output is complete is held
    until the process ends; with an explicit ``argv`` the signal mask is restored
    on return.

    Examples
    --------
    >>> main(["models"])  # doctest: +ELLIPSIS
    name         points  drive  model
    dong2007-v1       4  z4     Dong et al. (2007), variant I *
    ...
    0
    """
    import signal

    console = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    handlers = {}
    if threading_main():
        for sig in (signal.SIGINT, signal.SIGTERM):
            handlers[sig] = signal.signal(sig, _on_signal)
    try:
        if argv and argv[0] in DELEGATES:
            _lazy_dask_checks()
            return _delegate(argv[0], argv[1:])
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help(sys.stderr)
            return 2
        _lazy_dask_checks()
        return _COMMANDS[args.command](args)
    except SystemExit as e:
        return _exit_code(e)
    except HarmonicError as e:
        print(f"harmonic: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}", file=sys.stderr)
        return 2
    except BrokenPipeError:          # the reader of stdout went away (`harmonic impedance | head`): stop quietly
        _quiet_stdout()
        return 141                   # 128 + SIGPIPE, as a shell reports a writer killed by the closed pipe
    except OSError as e:
        where = f" {e.filename!r}" if getattr(e, "filename", None) else ""
        print(f"harmonic: error: cannot access{where}: {e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        status, name = _signal_status(e)
        print(f"harmonic: interrupted ({name})", file=sys.stderr)
        return status
    finally:
        for sig, old in handlers.items():
            signal.signal(sig, old)
        if _HELD and not console:
            signal.pthread_sigmask(signal.SIG_SETMASK, _HELD.pop())


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's flush at exit does not fail on the closed pipe again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def threading_main() -> bool:
    """Whether this is the main thread (only it can install signal handlers)."""
    import threading

    return threading.current_thread() is threading.main_thread()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
