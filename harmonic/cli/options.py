"""What the ``harmonic`` commands share: the one-line-error parsers, number types and common options.

Only :mod:`argparse` (and the standard library) is imported at module level, so
``harmonic --help`` stays fast; numpy and the solver load inside the functions
that need them.

- :class:`Parser`: an ``ArgumentParser`` whose errors are one line on stderr,
  ``harmonic: error: ...``, exit status 2; :class:`ErrorParser` raises the same
  line as a :class:`~harmonic.errors.HarmonicError` instead (``harmonic study``,
  ``harmonic respond``);
- :func:`number`, :func:`count`: argparse types naming the option in the error;
- :func:`add_frequency_options` / :func:`frequency_grid`, :func:`add_model_options`,
  :func:`add_excitation_options`, :func:`add_quiet`, :func:`bar_wanted`;
- :func:`guard`, :func:`error_line`: a command's ``main`` turning a user mistake
  into one line on stderr and exit status 2;
- :func:`run_module`: hand a command's arguments to another module's ``main``.

Examples
--------
>>> number("--force")("200")
200.0
>>> number("--force")("0")
Traceback (most recent call last):
...
argparse.ArgumentTypeError: must be > 0 and finite, got '0'
"""

from __future__ import annotations

import argparse
import math
import re
import sys

from ..errors import HarmonicError

__all__ = ["Parser", "ErrorParser", "FORMAT", "number", "count", "parse_amplitude", "amplitude", "FORCE_HELP",
           "ACCELERATION_HELP", "variants_help", "tool_mass_help", "add_tool_mass", "add_frequency_options",
           "frequency_grid",
           "add_model_options", "add_excitation_options", "add_quiet", "excitation_text", "bar_wanted", "measure_text", "mass_text",
           "WINDOW_ACCURACY", "WINDOW_MAX", "inputs_of", "window_seconds", "warn_window", "error_line", "oserror_line",
           "guard", "run_module", "forward"]

FORMAT = argparse.RawDescriptionHelpFormatter


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr, ``harmonic: error: ...``, exit status 2.

    A help text that cannot be written (``harmonic --help > /dev/full``) is an
    error too (argparse would drop it silently and exit 0).
    """

    def _print_message(self, message, file=None):  # noqa: D102 (argparse API)
        if not message:
            return
        file = sys.stdout if file is None else file
        try:
            file.write(message)
            file.flush()
        except BrokenPipeError:
            raise
        except OSError as e:
            print(f"harmonic: error: cannot write the help: {e.strerror or e}", file=sys.stderr)
            raise SystemExit(2) from None

    def error(self, message):  # noqa: D102 (argparse API)
        print(f"harmonic: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


class ErrorParser(argparse.ArgumentParser):
    """Argument errors become a one-line HarmonicError (no usage block; exit status 2 in the CLI)."""

    def error(self, message):  # noqa: D102 (argparse API)
        raise HarmonicError(f"{message} (see '{self.prog} --help')")


def number(name: str, *, allow_zero: bool = False):
    """argparse type: a finite float > 0 (or >= 0), the error naming the option."""

    def convert(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if not math.isfinite(x) or math.copysign(1.0, x) < 0 or (x == 0 and not allow_zero):   # -0 too
            raise argparse.ArgumentTypeError(f"must be {'>= 0' if allow_zero else '> 0'} and finite, got {text!r}")
        return x

    convert.__name__ = name
    return convert


#: Longest window [s] the window measure is documented to (its accuracy is stated up to 10^6 s).
WINDOW_MAX = 1e6


def window_seconds(text: str) -> float:
    """argparse type of ``--window``: a time T [s], 0 < T <= :data:`WINDOW_MAX`.

    Examples
    --------
    >>> window_seconds("300")
    300.0
    >>> window_seconds("1e300")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: must be at most 1e+06 s (the window measure's documented accuracy), got '1e300'
    """
    x = number("--window")(text)
    if x > WINDOW_MAX:
        raise argparse.ArgumentTypeError(f"must be at most {WINDOW_MAX:g} s (the window measure's documented "
                                         f"accuracy), got {text!r}")
    return x


window_seconds.__name__ = "--window"


def parse_amplitude(text: str, *, default: str) -> tuple[float, str]:
    """``(value, "peak" | "rms")`` of ``"10"``, ``"10rms"``, ``"14.1peak"`` (a bare number: ``default``); > 0, finite.

    Examples
    --------
    >>> parse_amplitude("10rms", default="peak"), parse_amplitude("14.1 peak", default="rms")
    ((10.0, 'rms'), (14.1, 'peak'))
    >>> parse_amplitude("200", default="peak")
    (200.0, 'peak')
    """
    m = re.fullmatch(r"\s*(.*?)\s*(rms|peak)?\s*", str(text), re.IGNORECASE)
    try:
        x = float(m.group(1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number with an optional rms or peak, e.g. 10rms or 14.1peak, "
                                         f"got {text!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0 and finite, got {text!r}")
    return x, (m.group(2) or default).lower()


def amplitude(name: str, *, default: str):
    """argparse type: an amplitude (:func:`parse_amplitude`) converted to the peak value, ``sqrt(2) rms``."""

    def convert(text: str) -> float:
        x, basis = parse_amplitude(text, default=default)
        return x * math.sqrt(2.0) if basis == "rms" else x

    convert.__name__ = name
    return convert


#: The help of ``--force`` and ``--acceleration``: what a bare number means.
FORCE_HELP = ("amplitude of the sine force on the drive point [N]: a bare number or 200peak is the peak amplitude "
              "F0, 141rms an rms value (default: 200 N peak, the paper's F0)")
ACCELERATION_HELP = ("prescribed sine acceleration of the drive point [m/s^2] instead of a force: a bare number or "
                     "10rms is an rms value (as ISO 5349 states vibration), 14.1peak a peak amplitude; the force "
                     "amplitude at each frequency is A_peak / |w^2 H_drive|")


def variants_help(default: str = "all") -> str:
    """The help of ``--variants``, the same in every command."""
    return ("'all' (the paper's study: iso10068-z, dong2007-v1..v4), 'catalog' (all seven catalog models: "
            "'harmonic models'), or a comma list of catalog names and .toml model files "
            f"(default: {default})")


def tool_mass_help(default: float) -> str:
    """The help of ``--tool-mass`` with its default (6 kg: the paper's; 0: ISO 10068's bare hand-arm)."""
    why = ("ISO 10068 states the impedance of the hand-arm without a tool" if default == 0
           else "the paper's tool")
    return f"tool mass on the drive point [kg] (default: {default:g}, {why})"


def add_tool_mass(p, *, default: float | None = 6.0) -> None:
    """``--tool-mass KG`` (>= 0) with its default in the help; None: each model's own, catalog models 6 kg."""
    p.add_argument("--tool-mass", type=number("--tool-mass", allow_zero=True), default=default, metavar="KG",
                   help=tool_mass_help(6.0 if default is None else default))


def count(text: str) -> int:
    """argparse type: a whole number >= 2 (``--points``)."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if n < 2:
        raise argparse.ArgumentTypeError(f"must be >= 2, got {text!r}")
    return n


def add_frequency_options(p) -> None:
    """The frequency options of ``harmonic sweep`` (and ``harmonic responses``); read by :func:`frequency_grid`."""
    p.add_argument("--fmin", type=number("--fmin"), default=None, metavar="HZ",
                   help="lowest frequency [Hz] (default: 1)")
    p.add_argument("--fmax", type=number("--fmax"), default=None, metavar="HZ",
                   help="highest frequency [Hz] (default: 1000)")
    p.add_argument("--points", type=count, default=None, metavar="N",
                   help="number of frequencies from fmin to fmax (default: 1000)")
    spacing = p.add_mutually_exclusive_group()
    spacing.add_argument("--log", dest="log", action="store_const", const=True, default=None,
                         help="log-spaced frequencies from fmin to fmax (the default)")
    spacing.add_argument("--linear", dest="log", action="store_const", const=False,
                         help="evenly spaced frequencies from fmin to fmax")
    p.add_argument("--frequencies", type=number("--frequencies"), nargs="+", default=None, metavar="HZ",
                   help="explicit frequencies [Hz] instead of --fmin/--fmax/--points, e.g. 16 30 60 90")


def frequency_grid(args, models=None, *, sizer=None):
    """The frequencies of a sweep command and how they were made; sized before they are allocated.

    ``models``: sized as a sweep (:func:`harmonic.sweep.check_size`); ``sizer(n)``:
    any other check of ``n`` frequencies (``harmonic responses``), called first.
    """
    import numpy as np

    from ..sweep import check_size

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
    if sizer is not None:
        sizer(n)                                                    # before the grid itself is allocated
    if models is not None:
        check_size(models, n, window=args.window, copies=2.0)       # before the grid itself is allocated
    grid = np.geomspace(fmin, fmax, n) if log else np.linspace(fmin, fmax, n)
    return grid, f"{fmin:g}-{fmax:g} Hz, {'log' if log else 'linear'}"


def add_excitation_options(p) -> None:
    """``--force N`` or ``--acceleration A`` (mutually exclusive; argparse rejects both in one line)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--force", type=amplitude("--force", default="peak"), default=None, metavar="N",
                   help=FORCE_HELP)
    g.add_argument("--acceleration", type=amplitude("--acceleration", default="rms"), default=None, metavar="A",
                   help=ACCELERATION_HELP)


def add_model_options(p, *, variants_default: str = "all", acceleration: bool = False) -> None:
    """``--variants``, ``--window``, ``--force`` (or also ``--acceleration``), ``--tool-mass``, ``--quiet``."""
    p.add_argument("--variants", default=variants_default, metavar="LIST",
                   help=variants_help(variants_default))
    p.add_argument("--window", type=window_seconds, default=None, metavar="T",
                   help="RMS over [0, T] s of the response from rest (the paper: 300); "
                        "default: steady state")
    if acceleration:                 # --force or --acceleration
        add_excitation_options(p)
    else:
        p.add_argument("--force", type=amplitude("--force", default="peak"), default=200.0, metavar="N",
                       help=FORCE_HELP)
    add_tool_mass(p, default=None)
    add_quiet(p)


def add_quiet(p) -> None:
    """``--quiet`` / ``-q``: no progress bar."""
    p.add_argument("--quiet", "-q", action="store_true",
                   help="no progress bar (bars show on a terminal only, for work that takes more than 2 s)")


def bar_wanted(args) -> bool:
    """Whether to show a progress bar: not ``--quiet`` and stderr is a terminal."""
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


def measure_text(ds) -> str:
    """``"steady state"`` or ``"RMS over T s from rest"``, from a result's attrs."""
    if ds.attrs.get("measure") == "window":
        return f"RMS over {float(ds.attrs['window']):g} s from rest"
    return "steady state"


def excitation_text(ds) -> str:
    """``"F0 = 200 N peak"`` or ``"prescribed acceleration 14.14 m/s^2 peak (10 rms)"``, from a result's attrs."""
    if ds.attrs.get("excitation") == "acceleration":
        a = float(ds.attrs["acceleration"])
        return f"prescribed acceleration {a:.4g} m/s^2 peak ({a / math.sqrt(2.0):.4g} rms)"
    return f"F0 = {float(ds.attrs['force_amplitude']):g} N peak"


def mass_text(ds) -> str:
    """``"tool mass 6 kg"`` (or ``6/0.5 kg`` for one mass per variant), from a result's attrs."""
    mass = ds.attrs.get("tool_mass")
    if isinstance(mass, (list, tuple)) or getattr(mass, "ndim", 0):
        return "tool mass " + "/".join(f"{float(x):g}" for x in list(mass)) + " kg"
    return f"tool mass {float(mass):g} kg"


#: Below this T * f the window measure loses relative accuracy (user guide: The window from rest, docs/guide/window.rst).
WINDOW_ACCURACY = 1e-3


def warn_window(window, f) -> None:
    """A warning line on stderr when ``window * min(f)`` is below :data:`WINDOW_ACCURACY` periods."""
    if window is None:
        return
    low = float(min(f)) * window
    if low < WINDOW_ACCURACY:
        print(f"harmonic: warning: --window {window:g} s is {low:.3g} periods at {float(min(f)):g} Hz, below "
              f"the {WINDOW_ACCURACY:g} periods where the window measure keeps its relative accuracy",
              file=sys.stderr)


def inputs_of(args) -> list[str]:
    """The files a command reads: its model files (``--variants a.toml,...``), ``--random``, ``--excitation``, ``--recording``, the positional data files.

    Given to :func:`harmonic.io.check_target` so that ``--out`` never names one of
    them (also through a symlink or a hard link).
    """
    files = []
    variants = getattr(args, "variants", None)
    if isinstance(variants, str):
        files += [v.strip() for v in variants.split(",") if v.strip().lower().endswith(".toml")]
    for name in ("model", "random", "excitation", "recording", "file", "files", "path", "input", "data"):
        value = getattr(args, name, None)
        if isinstance(value, str):
            files.append(value)
        elif isinstance(value, (list, tuple)):
            files += [v for v in value if isinstance(v, str)]
    return files


def error_line(e: BaseException) -> str:
    """The one line ``harmonic: error: ...`` of a user mistake (the first line of its message)."""
    return f"harmonic: error: {str(e).splitlines()[0] if str(e) else type(e).__name__}"


def oserror_line(e: OSError) -> str:
    """The one line ``harmonic: error: cannot access 'FILE': REASON`` of a file that cannot be read or written."""
    where = f" {e.filename!r}" if getattr(e, "filename", None) else ""
    return f"harmonic: error: cannot access{where}: {e.strerror or e}"


def guard(call, *, oserror: bool = False) -> int:
    """Run ``call()``, turning a HarmonicError into one line on stderr and exit status 2, SystemExit into its code.

    With ``oserror``, an OSError (a file that cannot be read or written) is one line and 2 as well.
    """
    try:
        return call()
    except HarmonicError as e:
        print(error_line(e), file=sys.stderr)
        return 2
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else 0 if e.code is None else 2
    except OSError as e:
        if not oserror:
            raise
        print(oserror_line(e), file=sys.stderr)
        return 2


def run_module(module_name: str, command: str, argv: list[str]) -> int:
    """``module_name.main(argv)``; one line on stderr and exit status 2 if that module is not installed."""
    import importlib

    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        if e.name and module_name.startswith(e.name):
            print(f"harmonic: error: 'harmonic {command}' is not available: module {module_name} is not installed",
                  file=sys.stderr)
            return 2
        raise
    run = getattr(module, "main", None)
    if run is None:
        print(f"harmonic: error: 'harmonic {command}' is not available: {module_name} has no main()",
              file=sys.stderr)
        return 2
    code = run(list(argv))
    return int(code or 0)


def forward(module_name: str, command: str):
    """A ``main(argv=None)`` that runs ``module_name.main`` on ``argv`` (default ``sys.argv[1:]``), see :func:`run_module`."""

    def main(argv: list[str] | None = None) -> int:
        return run_module(module_name, command, list(sys.argv[1:] if argv is None else argv))

    main.__doc__ = f"Run ``harmonic {command}`` ({module_name}.main) on ``argv``; return the exit status."
    return main
