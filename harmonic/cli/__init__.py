"""The ``harmonic`` command line: one module per command, each with its parser and ``run``.

``main(argv)`` parses ``argv`` (default ``sys.argv[1:]``), runs one command and
returns its exit status, so it can be called in process (tests) as well as by the
``harmonic`` console script. Commands (the modules of this package):

- ``models`` (:mod:`harmonic.cli.models`): the catalog of built-in models;
- ``sweep`` (:mod:`harmonic.cli.sweep`): RMS powers over frequency and variants, written to ``.nc`` or ``.csv``;
- ``compare`` (:mod:`harmonic.cli.compare`): the paper's comparison (IP, IG, Table 5, segment shares);
- ``plot`` (:mod:`harmonic.cli.plot`): PNG figures of a saved sweep, responses or respond file;
- ``reproduce`` (:mod:`harmonic.cli.reproduce`): the paper reproduction report;
- ``validate``, ``study``, ``bench``, ``responses``, ``impedance``, ``respond``, ``exposure``
  (:data:`DELEGATES`): their arguments are handed unchanged to the ``main(argv)``
  of :mod:`harmonic.cli.validate` (:mod:`validation.cli`), :mod:`harmonic.cli.study`,
  :mod:`harmonic.cli.bench` (:mod:`validation.benchmark`), :mod:`harmonic.cli.responses`,
  :mod:`harmonic.cli.impedance`, :mod:`harmonic.cli.respond` and
  :mod:`harmonic.cli.exposure`.

The options several commands share (the one-line-error parser, number types,
frequency options, ``--out``/``--quiet``/``--tool-mass``) are in
:mod:`harmonic.cli.options`; signal handling in :mod:`harmonic.cli.signals`.

A user mistake (unknown variant, bad number, frequency <= 0, malformed model
file, unwritable output) prints one line ``harmonic: error: ...`` on stderr and
returns 2. Only argparse (and the command modules' parsers) is imported at
module level, so ``harmonic --help`` is fast; numpy, matplotlib and the solver
load inside the commands.

Examples
--------
>>> main(["sweep", "--frequencies", "0"])
2
"""

from __future__ import annotations

import argparse
import sys

from ..errors import HarmonicError
from .options import FORMAT, WINDOW_ACCURACY, Parser, error_line, oserror_line, run_module
from .signals import Interrupted, is_main_thread, on_signal, release_signals, status

__all__ = ["main", "build_parser", "DELEGATES", "COMMANDS", "Interrupted", "WINDOW_ACCURACY"]

#: Commands parsed here, by the ``add_parser`` and ``run`` of their module (in the order of ``--help``).
COMMANDS = ("models", "sweep", "compare", "plot", "reproduce")

#: Commands handed over unchanged to another module's ``main(argv)``: (module, one-line help).
DELEGATES = {
    "validate": ("harmonic.cli.validate", "time-domain cross-check of the closed forms (delegates to validation.cli)"),
    "study": ("harmonic.cli.study", "parameter and design studies (delegates to harmonic.cli.study)"),
    "bench": ("harmonic.cli.bench", "performance benchmarks (delegates to validation.benchmark)"),
    "responses": ("harmonic.cli.responses", "impedance, apparent mass, transmissibility, absorbed power (to .nc/.csv)"),
    "impedance": ("harmonic.cli.impedance", "driving-point impedance per variant, 10-500 Hz third octaves"),
    "respond": ("harmonic.cli.respond", "response to pulse trains, random bands, excitation files, recordings"),
    "fit": ("harmonic.cli.fit", "fit model parameters to measured impedance/transmissibility (CSV) -> model file"),
    "exposure": ("harmonic.cli.exposure", "daily vibration exposure A(8) of recordings (ISO 5349-1, EU 2002/44/EC)"),
}


def _command(name: str):
    import importlib

    return importlib.import_module(f"{__name__}.{name}")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``harmonic`` (all commands; the delegated ones are listed for --help only).

    Examples
    --------
    >>> args = build_parser().parse_args(["sweep", "--frequencies", "16", "90", "--window", "300"])
    >>> args.command, args.frequencies, args.window, args.out
    ('sweep', [16.0, 90.0], 300.0, 'sweep.nc')
    """
    parser = Parser(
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
        formatter_class=FORMAT,
    )
    from .._version import __version__

    parser.add_argument("--version", action="version", version=f"harmonic {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for name in COMMANDS:
        _command(name).add_parser(sub)
    for name, (module, text) in DELEGATES.items():
        sub.add_parser(name, help=text, add_help=False,
                       description=f"All arguments are passed to {module}.main; "
                                   f"see 'harmonic {name} --help'.")
    return parser


def _exit_code(e: SystemExit) -> int:
    if e.code is None:
        return 0
    if isinstance(e.code, int):
        return e.code
    print(e.code, file=sys.stderr)
    return 1


#: Commands that never touch xarray, or import it themselves only when they need it (``sweep``: not for its
#: default run, see :mod:`harmonic.cli.sweep`): its import (about 0.5-1 s with pandas) is not paid for them.
_NO_XARRAY = ("models", "sweep")


def _lazy_dask_checks() -> None:
    """In the command's own process, let xarray answer its dask checks without importing dask (:mod:`harmonic._xarray`).

    Only the ``harmonic`` command does this (its process is its own); ``import
    harmonic`` leaves xarray as it is for library users.
    """
    from .. import _xarray  # noqa: F401  (importing it wraps the checks)


def __getattr__(name: str):
    """``compare_text`` (now in :mod:`harmonic.cli.compare`), imported on first access."""
    if name == "compare_text":
        return _command("compare").compare_text
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
    import warnings

    console = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    _closed_streams()
    handlers = {}
    if is_main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            handlers[sig] = signal.signal(sig, on_signal)
    warned = warnings.catch_warnings()
    warned.__enter__()
    # a numpy RuntimeWarning (overflow, 0/0) never adds lines to a run: every result is checked for inf and
    # stray NaN (harmonic.finite.check_result) and a bad one is refused in one line
    warnings.simplefilter("ignore", RuntimeWarning)
    warnings.filterwarnings("ignore", category=UserWarning, module=r"distributed(\..*)?$")   # "large graph", ports
    try:
        if argv and argv[0] in DELEGATES:
            _lazy_dask_checks()
            return _flushed(run_module(DELEGATES[argv[0]][0], argv[0], argv[1:]))
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help(sys.stderr)
            return 2
        if args.command not in _NO_XARRAY:
            _lazy_dask_checks()
        return _flushed(_command(args.command).run(args))
    except SystemExit as e:
        return _flushed(_exit_code(e))
    except HarmonicError as e:
        print(error_line(e), file=sys.stderr)
        return 2
    except BrokenPipeError:          # the reader of stdout went away (`harmonic impedance | head`): stop quietly
        _quiet_stdout()
        return 141                   # 128 + SIGPIPE, as a shell reports a writer killed by the closed pipe
    except OSError as e:
        print(oserror_line(e), file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        code, name = status(e)
        print(f"harmonic: interrupted ({name})", file=sys.stderr)
        return code
    finally:
        warned.__exit__(None, None, None)
        for sig, old in handlers.items():
            signal.signal(sig, old)
        if not console:
            release_signals()


def _closed_streams() -> None:
    """A closed stdout or stderr (``harmonic ... >&-``) becomes /dev/null: the command runs, its messages are lost."""
    import os

    for name in ("stdout", "stderr"):
        if getattr(sys, name) is None:
            setattr(sys, name, open(os.devnull, "w"))


def _flushed(code: int) -> int:
    """``code``, or 2 with one line on stderr if stdout cannot take what was printed (``> /dev/full``)."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as e:
        _quiet_stdout()
        print(f"harmonic: error: cannot write to standard output: {e.strerror or e}", file=sys.stderr)
        return 2 if code == 0 else code
    return code


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's flush at exit does not fail on the closed pipe again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass

