"""Command line of the time-domain validation: ``harmonic validate`` or ``python -m validation``.

Runs :func:`validation.crosscheck`, prints the tables, writes
``<out>/validation.md`` with its figure and returns the exit status: 0 when every
tight-setting difference is within tolerance, 1 when one is not, 2 on a user
mistake (one line on stderr).

Examples
--------
>>> main(["--duration", "-1"])
2
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from harmonic import HarmonicError
from harmonic.cli.options import number as _number   # the same argparse number type as the other commands

__all__ = ["main", "build_parser", "check_writable", "QUICK"]

_EPILOG = """\
examples:
  harmonic validate                      the paper's 20 cases, 300 s, tight and paper settings;
                                         writes reports/validation.md and reports/validation-transient.png
  harmonic validate --settings tight     only the converged solver (the < 5 min benchmark)
  harmonic validate --quick              one case of each path (about 8 s), prints the tables only
  harmonic validate --quick --out /tmp/v writes the quick report to /tmp/v
  harmonic validate --variants iso10068-z,my-model.toml --frequencies 16 40 --duration 60
  python -m validation --quick           the same without the harmonic command

exit status: 0 all tight differences within tolerance (window 1e-5, steady 1e-6),
             1 some difference exceeds it, 2 bad input.
"""

#: The cases of ``--quick``: each path crossed once, in about 8 s of CPU. One sine case (iso10068-z
#: at 16 Hz over 20 s: its slowest mode decays by exp(-30) in 17 s, so the late window meets the
#: steady state) under both solver settings, closed window and steady state; the excitations'
#: quick set (pulses by shooting on dong2007-v2, random records on dong2007-v3).
QUICK = {"variants": ("iso10068-z",), "frequency": (16.0,), "duration": 20.0}


class _Parser(argparse.ArgumentParser):
    """Argument errors become a HarmonicError (one line, exit status 2 in :func:`main`)."""

    def error(self, message):  # noqa: D102 (argparse API)
        raise HarmonicError(f"{message} (see '{self.prog} --help')")


def check_writable(path: str | os.PathLike, *, directory: bool, option: str = "--out") -> Path:
    """Check before any work that ``path`` can be written; return it as a Path.

    ``directory``: ``path`` is a directory to write into (it may not exist yet),
    else a file. The path, or its nearest existing ancestor, must be a writable
    directory (an existing file must be writable). Raises a one-line
    :class:`HarmonicError` naming ``option`` and the path.

    Examples
    --------
    >>> check_writable("/dev/null/reports", directory=True)
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: --out: cannot write '/dev/null/reports': '/dev/null' is not a writable directory
    """
    path = Path(path)
    if not directory:
        if path.is_dir():
            raise HarmonicError(f"{option}: {str(path)!r} is a directory, give a file name")
        if path.exists() and not os.access(path, os.W_OK):
            raise HarmonicError(f"{option}: cannot write {str(path)!r}: the file is not writable")
    elif path.exists() and not path.is_dir():
        raise HarmonicError(f"{option}: {str(path)!r} is a file, give a directory")
    base = path if directory else path.parent
    base = base.absolute()
    while not base.exists() and base != base.parent:
        base = base.parent
    if not (base.is_dir() and os.access(base, os.W_OK | os.X_OK)):
        raise HarmonicError(f"{option}: cannot write {str(path)!r}: {str(base)!r} is not a writable directory")
    return path


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (``prog="harmonic validate"``)."""
    p = _Parser(prog="harmonic validate", formatter_class=argparse.RawDescriptionHelpFormatter,
                description="Time-domain cross-check of harmonic's closed forms: integrate the equations of "
                            "motion from rest with scipy (as the paper did in Simulink), take the RMS powers from "
                            "the time series and compare them with harmonic.sweep (window T and steady state).",
                epilog=_EPILOG)
    p.add_argument("--quick", action="store_true",
                   help="each path once: iso10068-z at 16 Hz over 20 s (both settings), pulses on dong2007-v2, "
                        "random records on dong2007-v3 (about 8 s); no report unless --out")
    p.add_argument("--settings", default="tight,paper", metavar="LIST",
                   help="solver settings to run, comma-separated: tight (DOP853, rtol 1e-10, checked against "
                        "the tolerances), paper (LSODA, rtol 1e-3, steps 1e-4..1e-3 s) (default: tight,paper)")
    p.add_argument("--variants", default=None, metavar="LIST",
                   help="catalog names or .toml model files, comma-separated, or 'all' (default: all)")
    p.add_argument("--frequencies", type=_number("--frequencies"), nargs="+", default=None, metavar="HZ",
                   help="excitation frequencies in Hz (default: 16 30 60 90)")
    p.add_argument("--duration", type=_number("--duration"), default=None, metavar="T",
                   help="simulated time from rest in s, the RMS window (default: 300)")
    p.add_argument("--force", type=_number("--force"), default=200.0, metavar="N",
                   help="force amplitude on the drive point in N (default: 200)")
    p.add_argument("--tool-mass", type=_number("--tool-mass", allow_zero=True), default=6.0, metavar="KG",
                   help="tool mass on the drive point in kg (default: 6)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write DIR/validation.md and DIR/validation-transient.png "
                        "(default: reports, or nothing with --quick)")
    p.add_argument("--no-report", action="store_true", help="print the tables only, write nothing")
    p.add_argument("--no-figure", action="store_true", help="write the report without the figure (faster)")
    p.add_argument("--quiet", "-q", "--no-progress", dest="quiet", action="store_true",
                   help="no progress bar (bars show on stderr when it is a terminal only)")
    p.add_argument("--no-excitations", action="store_true",
                   help="skip the pulse-train and random-band cross-check of harmonic.respond (validation.forced; "
                        "skipped anyway with --variants or --frequencies)")
    return p


def _with_bar(bars: bool, call):
    """``call(step)`` with ``step(text)`` advancing a tqdm bar on stderr (``bars``), else ``step`` None."""
    if not bars:
        return call(None)
    from tqdm.auto import tqdm

    with tqdm(desc="excitations", unit="case", file=sys.stderr, leave=False) as bar:
        def step(text):
            bar.set_postfix_str(text)
            bar.update(1)
        return call(step)


def _run(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    from .crosscheck import crosscheck
    from .report import summary, tables, write_report

    settings = [s.strip() for s in args.settings.split(",") if s.strip()]
    out = None if args.no_report else (args.out or (None if args.quick else "reports"))
    if out is not None:
        check_writable(out, directory=True)        # before the simulations, not after minutes of work
    figure = out is not None and not args.no_figure
    cases = {k: v for k, v in QUICK.items()} if args.quick else {"variants": None, "frequency": None, "duration": None}
    for key, given in (("variants", args.variants), ("frequency", args.frequencies), ("duration", args.duration)):
        if given is not None:
            cases[key] = given
    bars = not args.quiet and sys.stderr.isatty()  # tqdm bars on a terminal only: nothing in a pipe or a file
    check = crosscheck(cases["variants"], cases["frequency"], cases["duration"], settings=settings,
                       force=args.force, tool_mass=args.tool_mass, series=figure, progress=bars)
    excitations = None                             # validation.forced: pulses and random bands vs harmonic.respond
    if not (args.no_excitations or args.variants or args.frequencies):
        from .forced import crosscheck_excitations, render

        excitations = _with_bar(bars, lambda step: crosscheck_excitations(quick=args.quick, progress=step))
    tab = tables(check)
    for name in check.numeric:
        print(f"## {name}: numeric vs closed form, max |relative difference| over points\n")
        print(tab[f"differences-{name}"] + "\n")
        if name != "tight":
            print(f"## {name}: solver error vs start-up transient [%]\n")
            print(tab[f"solver-{name}"] + "\n")
    if "table5" in tab:
        print("## Table 5, |IG - 100 %| from each source\n")
        print(tab["table5"] + "\n")
    print("## Timing\n")
    print(tab["timing"] + "\n")
    if out is not None:
        command = "harmonic validate" + ("" if not argv else " " + shlex.join(argv))
        try:
            paths = write_report(check, out, figure=figure, command=command)
            if excitations is not None:
                with open(paths[0], "a", encoding="utf-8") as handle:
                    handle.write("\n" + render(excitations) + "\n")
        except OSError as e:
            raise HarmonicError(f"--out: cannot write to {out!r}: {e.strerror or e}") from None
        print("wrote " + ", ".join(str(p) for p in paths))
    for line in summary(check):
        print(line)
    for line in check.failures():
        print(f"FAIL {line}")
    passed = check.passed and (excitations is None or excitations["passed"])
    if excitations is not None:
        print(render(excitations) + "\n")
    print(f"{'PASS' if passed else 'FAIL'} ({check.elapsed:.1f} s)")
    return 0 if passed else 1


def main(argv: list[str] | None = None) -> int:
    """Run ``harmonic validate`` on ``argv`` (default ``sys.argv[1:]``); return the exit status (0, 1 or 2)."""
    import warnings

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        with warnings.catch_warnings():           # a run too short to settle: one line, not a source listing
            from .simulate import UnsettledWarning

            warnings.simplefilter("always", UnsettledWarning)
            warnings.showwarning = lambda message, *args, **kwargs: print(f"harmonic: warning: {message}",
                                                                          file=sys.stderr)
            return _run(argv)
    except HarmonicError as e:
        print(f"harmonic: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}",
              file=sys.stderr)
        return 2
    except SystemExit as e:         # --help
        return int(e.code or 0)
