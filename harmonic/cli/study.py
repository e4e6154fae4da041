"""``harmonic study``: parameter grids and Monte Carlo studies from the command line.

:func:`main` parses the arguments, runs :func:`harmonic.study.study` (``--vary``)
or :func:`harmonic.montecarlo.montecarlo` (``--monte-carlo``), in memory or on
dask (``--workers`` starts a ``LocalCluster``, ``--scheduler`` joins a running
one), shows a tqdm progress bar, prints a short summary and writes the Dataset:

- ``.nc``: NetCDF-4 (h5netcdf) through :func:`harmonic.io.write`: the complex
  ``displacement`` is stored with a trailing ``complex = [real, imag]`` dim
  (attribute ``complex_encoding = "real_imag"``); :func:`harmonic.io.read` turns
  it back into the complex variable;
- ``.zarr``: a Zarr store with the same encoding, when ``zarr`` is installed.

User errors raise :class:`harmonic.HarmonicError` (the top-level ``harmonic`` CLI
maps it to one line ``harmonic: error: ...`` on stderr and exit status 2);
``python -m harmonic.cli.study`` does the same itself. Argument errors are one line
too (no usage block), and every input (options, ``--vary`` names and values, the
grounding of the varied models, ``--out``) is checked before the progress bar
starts, so an error is the only line on stderr.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from ..errors import HarmonicError
from .options import (ACCELERATION_HELP, FORCE_HELP, WINDOW_MAX, ErrorParser, amplitude, error_line, inputs_of,
                      tool_mass_help, variants_help)

__all__ = ["main", "parse_vary", "build_parser"]

#: The names of ``--quantity`` (:data:`harmonic.studyquantities.QUANTITIES`, listed here so that the
#: parser does not import the science modules).
_QUANTITY_NAMES = ("powers", "input_power", "absorbed", "a_hw", "a_rms", "impedance", "apparent_mass",
                   "transmissibility")

_EXAMPLES = """\
examples:
  harmonic study --variants all --frequencies 16 30 60 90 --vary tool_mass=1:12:12 --window 300 --out tool.nc
  harmonic study --variants dong2007-v2 --fmin 5 --fmax 500 --points 200 \\
      --vary z2-z4.k=2e4:6e4:9 --vary tool_mass=2,6,10 --out grid.nc
  harmonic study --variants all --monte-carlo 2000 --cv 0.15 --seed 2015 --out mc.nc   # steady state, 1 s
  harmonic study --variants dong2007-v2 --points 1000 --fmax 1000 --monte-carlo 100000 --workers 2 --out big.nc
  harmonic study --variants all --fmin 8 --fmax 1000 --points 50 --vary tool_mass=1:12:12 \
      --quantity absorbed --quantity a_hw --acceleration 10rms --out absorbed.nc

parameters are named as in the model files: <point>.mass (z3.mass), <element>.k and
<element>.c with element ids a-b (z2-z4.k, ground-z1.c), tool_mass, force.
NAME=START:STOP:COUNT is a linear range (COUNT values, both ends included);
NAME=V1,V2,... a list. Several --vary make an outer grid.
frequencies: without options the paper's 16, 30, 60, 90 Hz; --fmin/--fmax/--points give a
range spaced as in 'harmonic sweep' (log by default, --linear; 1000 points; 1-1000 Hz).
The result is sized first: beyond the available memory the study is refused (exit 2).
"""


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``harmonic study`` (prog ``"harmonic study"``).

    Examples
    --------
    >>> build_parser().parse_args(["--bogus"])
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: unrecognized arguments: --bogus (see 'harmonic study --help')
    """
    p = ErrorParser(
        prog="harmonic study", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Design studies: RMS power over parameter grids or Monte Carlo samples of body parameters.",
        epilog=_EXAMPLES)
    p.add_argument("--variants", default="all",
                   help=variants_help())
    g = p.add_argument_group("frequencies (default: the paper's 16 30 60 90 Hz; a range is spaced as in "
                             "'harmonic sweep': log, 1000 points, 1-1000 Hz)")
    g.add_argument("--frequencies", type=float, nargs="+", metavar="HZ", help="explicit frequencies [Hz]")
    g.add_argument("--fmin", type=float, help="lowest frequency [Hz] (default 1)")
    g.add_argument("--fmax", type=float, help="highest frequency [Hz] (default 1000)")
    g.add_argument("--points", type=int, help="number of frequencies from fmin to fmax (default 1000)")
    spacing = g.add_mutually_exclusive_group()
    spacing.add_argument("--log", dest="spacing", action="store_const", const="log",
                         help="log-spaced frequencies (the default for a range)")
    spacing.add_argument("--linear", dest="spacing", action="store_const", const="linear",
                         help="evenly spaced frequencies")
    s = p.add_argument_group("study")
    s.add_argument("--vary", action="append", default=[], metavar="NAME=START:STOP:COUNT",
                   help="parameter axis (repeatable; NAME=V1,V2,... for a list)")
    s.add_argument("--monte-carlo", type=int, metavar="N", help="Monte Carlo over body parameters with N samples")
    s.add_argument("--cv", type=float, default=0.15, help="coefficient of variation of the draws (default 0.15)")
    s.add_argument("--seed", type=int, help="seed of the draws (default: fresh, recorded in the file)")
    s.add_argument("--distribution", default="lognormal", help="lognormal (default), normal or uniform")
    s.add_argument("--quantity", action="append", metavar="Q", choices=_QUANTITY_NAMES,
                   help="what to compute (repeatable): powers (the paper's RMS powers, the default), input_power, "
                        "absorbed (per element and body segment), a_hw (Wh-weighted rms acceleration of the "
                        "handle), a_rms, impedance, apparent_mass, transmissibility")
    s.add_argument("--window", type=float, metavar="T", help="RMS over [0, T] s from rest (default: steady state)")
    x = s.add_mutually_exclusive_group()
    x.add_argument("--force", type=amplitude("--force", default="peak"), default=200.0, metavar="N",
                   help=FORCE_HELP)
    x.add_argument("--acceleration", type=amplitude("--acceleration", default="rms"), metavar="A",
                   help=ACCELERATION_HELP)
    s.add_argument("--tool-mass", type=float, default=6.0, metavar="KG", help=tool_mass_help(6.0))
    d = p.add_argument_group("dask (optional extra: pip install \"harmonic[dask]\")")
    d.add_argument("--workers", type=int, metavar="N", help="run on a local dask cluster of N worker processes")
    d.add_argument("--scheduler", metavar="ADDRESS", help="run on a running dask scheduler (tcp://host:8786)")
    d.add_argument("--chunk", type=int, metavar="N",
                   help="samples / values of the first parameter axis per dask chunk (default: about 4 per worker)")
    p.add_argument("--out", metavar="PATH", help="write the Dataset (.nc, or .zarr if zarr is installed)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar and no summary")
    return p


def parse_vary(text: str) -> tuple[str, np.ndarray]:
    """``NAME=START:STOP:COUNT`` (linear range) or ``NAME=V1,V2,...`` -> (name, values).

    Examples
    --------
    >>> parse_vary("tool_mass=1:12:12")[1].tolist()[:3]
    [1.0, 2.0, 3.0]
    >>> parse_vary("z2-z4.k=2e4,3e4")
    ('z2-z4.k', array([20000., 30000.]))
    >>> parse_vary("tool_mass=1:2")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: --vary 'tool_mass=1:2': give NAME=START:STOP:COUNT or NAME=V1,V2,...
    """
    name, eq, spec = text.partition("=")
    bad = HarmonicError(f"--vary {text!r}: give NAME=START:STOP:COUNT or NAME=V1,V2,...")
    if not eq or not name.strip() or not spec.strip():
        raise bad
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError(spec)
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise bad from None
    if ":" in spec:
        if count < 1:
            raise HarmonicError(f"--vary {text!r}: COUNT must be >= 1, got {count}")
        from ..limits import check_memory
        from ..study import study_bytes

        # the least study of COUNT values (1 variant, 1 frequency, 1 point), before the values are allocated;
        # the whole study is sized again with its variants, frequencies and points
        check_memory(study_bytes(1, {"vary": count}, 1, 1), what=f"--vary {name.strip()} with {count} values",
                     hint="ask for fewer values")
        values = np.linspace(start, stop, count)
    return name.strip(), values


def _frequencies(args) -> np.ndarray | tuple:
    from ..sweep import PAPER_FREQUENCIES

    ranged = any(v is not None for v in (args.fmin, args.fmax, args.points)) or args.spacing is not None
    if args.frequencies is not None:
        if ranged:
            raise HarmonicError("frequencies: give --frequencies or --fmin/--fmax/--points/--log/--linear, "
                                "not both")
        return np.array(args.frequencies)
    if not ranged:
        return PAPER_FREQUENCIES
    fmin = 1.0 if args.fmin is None else args.fmin
    fmax = 1000.0 if args.fmax is None else args.fmax
    points = 1000 if args.points is None else args.points
    if points < 1:
        raise HarmonicError(f"--points must be >= 1, got {points}")
    if not (fmin > 0 and fmax >= fmin):
        raise HarmonicError(f"frequencies: need 0 < fmin <= fmax, got fmin={fmin!r}, fmax={fmax!r}")
    return np.linspace(fmin, fmax, points) if args.spacing == "linear" else np.geomspace(fmin, fmax, points)


def _check_out(out: str | None, inputs=()) -> Path | None:
    if out is None:
        return None
    path = Path(out)
    suffix = path.suffix.lower()
    if suffix == ".zarr":
        try:
            import zarr  # noqa: F401
        except ImportError:
            raise HarmonicError(f"out: {out!r}: writing .zarr needs the zarr package (pip install zarr); "
                                "use .nc") from None
    elif suffix != ".nc":
        raise HarmonicError(f"out: unknown file suffix {path.suffix or '(none)'!r} in {out!r} (use .nc or .zarr)")
    from ..io import check_target

    return check_target(path, inputs=inputs)


def _write(ds, path: Path) -> None:
    from .. import io

    io.write(ds, path)              # .nc and .zarr alike: atomic, a completion marker, signal-safe


def _compute(ds, client, quiet: bool):
    """Compute a lazy Dataset, with a progress bar over its output chunks."""
    from tqdm.auto import tqdm

    if client is not None:
        from distributed import as_completed, futures_of

        persisted = client.persist(ds)
        futures = futures_of(persisted)
        for _ in tqdm(as_completed(futures), total=len(futures), desc="chunks", unit="chunk", delay=2.0,
                      disable=True if quiet else None):
            pass
        return persisted.compute()
    from dask.callbacks import Callback

    class _Bar(Callback):
        def _start_state(self, dsk, state):
            self.bar = tqdm(total=sum(len(state[k]) for k in ("ready", "waiting", "running")),
                            desc="tasks", unit="task", delay=2.0, disable=True if quiet else None)

        def _posttask(self, key, result, dsk, state, worker_id):
            self.bar.update(1)

        def _finish(self, dsk, state, errored):
            self.bar.close()

    with _Bar():
        return ds.compute(scheduler="threads")


def _summary(ds, mc: bool) -> str:
    """A few lines for the terminal: dims, and the Table 5 verdict for a Monte Carlo with the reference."""
    lines = ["dims: " + ", ".join(f"{d}={n}" for d, n in ds.sizes.items())]
    if mc and "total" in ds:
        from ..catalog import REFERENCE
        from ..montecarlo import montecarlo_summary

        if REFERENCE in ds.variant.values and ds.sizes["variant"] > 2:
            s = montecarlo_summary(ds)
            lines.append("how often each variant is the closest to ISO 10068 (smallest |IG - 100|) [%]:")
            closest = s.closest.dropna("variant", how="all")
            if closest.sizes["frequency"] > 8:          # a terminal line: 8 frequencies, evenly picked
                closest = closest.isel(frequency=_eight(closest.sizes["frequency"]))
            freq = " ".join(f"{f:>8g}" for f in closest.frequency.values)
            lines.append(f"  {'variant':<14}{freq}  all f at once")
            for v in closest.variant.values:
                row = " ".join(f"{x:8.1f}" for x in closest.sel(variant=v).values)
                lines.append(f"  {v:<14}{row}  {float(s.closest_all.sel(variant=v)):8.1f}")
            return "\n".join(lines)
    for name, what in _SUMMARY:
        if name not in ds:
            continue
        t = abs(ds[name]) if ds[name].dtype.kind == "c" else ds[name]
        if "segment" in t.dims:
            t = t.sum("segment", min_count=1)
        t = t.median([d for d in t.dims if d not in ("variant", "frequency")])
        if t.sizes["frequency"] > 8:
            t = t.isel(frequency=_eight(t.sizes["frequency"]))
        lines.append(f"median {what} over the {'samples' if mc else 'study'} [{ds[name].attrs.get('units', '')}]:")
        for v in t.variant.values:
            lines.append(f"  {v:<14}" + " ".join(f"{x:10.4g}" for x in t.sel(variant=v).values))
    return "\n".join(lines)


#: The variables the summary shows, in order, with their name on the terminal.
_SUMMARY = (("total", "total RMS power"), ("input_power", "input power"),
            ("absorbed_segment", "absorbed power (all segments)"), ("a_hw", "a_hw"), ("a_rms", "a_rms"),
            ("impedance", "|impedance|"), ("apparent_mass", "|apparent mass|"))


def _eight(size: int):
    """Indices of 8 evenly picked frequencies (a terminal line)."""
    return np.unique(np.linspace(0, size - 1, 8).round().astype(int))


def main(argv: list[str] | None = None) -> int:
    """Run ``harmonic study`` with ``argv`` (default ``sys.argv[1:]``); return the exit status.

    Raises :class:`harmonic.HarmonicError` for bad input (one line naming it).

    Examples
    --------
    >>> main(["--variants", "iso10068-z", "--frequencies", "16", "--vary", "tool_mass=2,6", "--quiet"])
    0
    """
    args = build_parser().parse_args(argv)
    f, out, vary, nvariants, points = _check(args)
    use_dask = args.workers is not None or args.scheduler is not None or args.chunk is not None
    from ..parallel import dask_client, require_dask

    if use_dask:
        require_dask("--workers/--scheduler/--chunk")
    ds = _study(args, f, vary, points, use_dask, dask_client)
    from ..finite import check_result

    check_result(ds)                  # no inf or stray NaN printed or written
    if not args.quiet:
        print(_summary(ds, args.monte_carlo is not None))
    if out is not None:
        _write(ds, out)
        if not args.quiet:
            print(f"wrote {out}")
    elif not args.quiet:
        print("nothing saved (give --out PATH.nc to write the Dataset)")
    return 0


def _mute_cluster_teardown() -> None:
    """After an interrupt, the local cluster's teardown (its loggers, warnings, atexit hooks) prints nothing.

    distributed logs "Event loop is closed", worker warnings and an AssertionError
    of its atexit ``close_clusters`` when its processes die of the same SIGINT; the
    interrupt is reported in one line by the caller, and nothing else is ours.
    """
    import logging
    import warnings

    for name in ("distributed", "tornado", "asyncio", "bokeh"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    warnings.simplefilter("ignore")
    try:
        import atexit

        import distributed.deploy.spec as spec

        atexit.unregister(spec.close_clusters)       # the cluster is closed by its context manager already
    except (ImportError, AttributeError):
        pass


def _study(args, f, vary, points, use_dask, dask_client):
    """The computed study or Monte Carlo Dataset, on a dask client if asked.

    With local workers, a SIGINT or SIGTERM mutes the cluster's teardown at the moment it arrives
    (:func:`_mute_cluster_teardown`), also while the cluster is still starting (under load that
    takes seconds): the interrupt is then reported in one line.
    """
    import signal

    from .signals import is_main_thread

    if args.workers is None or not is_main_thread():
        return _study_on(args, f, vary, points, use_dask, dask_client)
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def muted(signum, frame):
        _mute_cluster_teardown()
        handler = previous[signum]
        if callable(handler):
            handler(signum, frame)
        raise KeyboardInterrupt

    try:
        for s in previous:
            signal.signal(s, muted)
        return _study_on(args, f, vary, points, use_dask, dask_client)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _study_on(args, f, vary, points, use_dask, dask_client):
    with dask_client(workers=args.workers, scheduler=args.scheduler) as client:
        try:
            chunks = None
            if use_dask:
                nworkers = len(client.scheduler_info()["workers"]) if client is not None else 2
                if args.monte_carlo is not None:
                    axis, size = "sample", args.monte_carlo
                elif vary:
                    axis, size = next(iter(vary)), len(next(iter(vary.values())))
                else:
                    axis, size = "frequency", len(np.atleast_1d(f))
                chunks = {axis: args.chunk or max(1, -(-size // (4 * max(nworkers, 1))))}
            if use_dask:
                _check_chunks(args, f, vary, chunks, nworkers)
            with _LazyBar(total=points, desc="study", unit="pt", unit_scale=True, delay=2.0,
                          disable=True if (args.quiet or use_dask) else None) as bar:
                ds = _blamed(lambda: _run(args, f, vary, chunks, bar.update), args, f, use_dask)
            if use_dask:
                ds = _compute(ds, client, args.quiet)
        except KeyboardInterrupt:
            if args.workers is not None:
                _mute_cluster_teardown()      # before the cluster's teardown, which the interrupt reaches
            raise
    return ds


def _blamed(call, args, f, use_dask):
    """``call()``, a non-finite result at a huge ``--force``/``--acceleration`` named an overflow (not a resonance)."""
    if use_dask:
        return call()
    from ..sweep import resolve_variants
    from .overflow import sweep_overflow

    return sweep_overflow(call, args, resolve_variants(args.variants, tool_mass=args.tool_mass), f)


def _check(args):
    """Check every input of the parsed arguments before any work: (frequencies, out path, vary, variant count).

    Raises a one-line HarmonicError naming the option and the value.
    """
    from ..limits import check_memory
    from ..montecarlo import DISTRIBUTIONS
    from ..study import check_vary, study_bytes
    from ..sweep import _check_scalar, check_frequency, resolve_variants

    f = check_frequency(_frequencies(args))
    if args.window is not None and args.window > WINDOW_MAX:        # accuracy is documented to 10^6 s
        raise HarmonicError(f"window must be at most {WINDOW_MAX:g} s (the window measure's documented accuracy), "
                            f"got {args.window!r}")
    if args.tool_mass == 0 and math.copysign(1.0, args.tool_mass) < 0:
        raise HarmonicError("tool_mass must be >= 0 and finite, got -0.0")
    out = _check_out(args.out, inputs_of(args))
    if args.monte_carlo is not None and args.vary:
        raise HarmonicError("--vary and --monte-carlo cannot be combined")
    quantities = tuple(dict.fromkeys(args.quantity or ["powers"]))
    if args.window is not None and quantities != ("powers",):
        from ..study import check_respond
        from ..excitation import Sine

        check_respond(Sine(1.0), quantities, window=args.window, chunks=None, varied={})
        if args.workers is not None or args.scheduler is not None or args.chunk is not None:
            raise HarmonicError("--window with --quantity other than powers runs in this process only (no "
                                "--workers/--scheduler/--chunk)")
    if args.chunk is not None and args.chunk < 1:
        raise HarmonicError(f"--chunk must be >= 1, got {args.chunk}")
    if args.workers is not None and args.workers < 1:
        raise HarmonicError(f"--workers must be >= 1, got {args.workers}")
    _check_scalar(args.force, "force", allow_zero=False)
    if args.acceleration is not None:
        from ..sweep import excitation

        excitation(None, args.acceleration)
        if any(parse_vary(text)[0] == "force" for text in args.vary):
            raise HarmonicError("vary: 'force' cannot be varied with a prescribed acceleration")
    tool_mass = _check_scalar(args.tool_mass, "tool_mass", allow_zero=True)
    if args.window is not None:
        _check_scalar(args.window, "window", allow_zero=False)
    if args.monte_carlo is not None:
        if args.monte_carlo < 1:
            raise HarmonicError(f"--monte-carlo: samples must be a positive integer, got {args.monte_carlo}")
        _check_scalar(args.cv, "--cv", allow_zero=True)
        if args.distribution not in DISTRIBUTIONS:
            raise HarmonicError(f"--distribution must be one of {', '.join(DISTRIBUTIONS)}, "
                                f"got {args.distribution!r}")
        if args.seed is not None and args.seed < 0:
            raise HarmonicError(f"--seed must be >= 0, got {args.seed}")
    vary = {}
    for text in args.vary:
        name, values = parse_vary(text)
        if name in vary:
            raise HarmonicError(f"--vary: parameter {name!r} given twice ({text!r}); give all its values in one "
                                "--vary")
        vary[name] = values
    models = resolve_variants(args.variants, tool_mass=tool_mass)
    sets = args.monte_carlo if args.monte_carlo is not None else int(np.prod([len(v) for v in vary.values()]))
    points = len(models) * sets * f.size
    check_memory(study_bytes(len(models), {"set": sets}, f.size, max(m.n for m in models)),   # before any work
                 what=f"the study ({len(models)} variants x {sets} parameter sets x {f.size} frequencies)",
                 hint="fewer --vary values, samples or --points (the result is gathered in memory to write it)")
    check_vary(models, vary)
    return f, out, vary, len(models), points


def _check_chunks(args, f, vary, chunks, workers: int) -> None:
    """Refuse dask chunks whose results would not fit in the workers' share of the memory (one line)."""
    from ..limits import check_memory
    from ..study import study_bytes

    (axis, size), = chunks.items()
    other = (1 if args.monte_carlo is not None else
             int(np.prod([len(v) for k, v in vary.items() if k != axis])) if axis != "frequency" else 1)
    fsize = size if axis == "frequency" else np.atleast_1d(f).size
    check_memory(study_bytes(1, {"chunk": size * other}, fsize, 4) * max(workers, 1),
                 what=f"{max(workers, 1)} dask chunks of {size} {axis} values at once",
                 hint="a smaller --chunk")


class _LazyBar:
    """A tqdm bar that appears at the first update (an error before it prints nothing on stderr)."""

    def __init__(self, **kwargs):
        self.kwargs, self.bar = kwargs, None

    def update(self, n: int = 1) -> None:
        if self.bar is None:
            from tqdm.auto import tqdm

            self.bar = tqdm(**self.kwargs)
        self.bar.update(n)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False


def _run(args, f, vary, chunks, progress):
    """The study or Monte Carlo Dataset of the parsed arguments (lazy when ``chunks``)."""
    if args.monte_carlo is not None:
        from ..montecarlo import montecarlo

        return montecarlo(args.variants, f, samples=args.monte_carlo, spread=args.cv, seed=args.seed,
                          distribution=args.distribution, window=args.window,
                          force=args.force if args.acceleration is None else None, acceleration=args.acceleration,
                          tool_mass=args.tool_mass, chunks=chunks, progress=progress,
                          quantity=args.quantity or "powers")
    from ..study import study

    return study(args.variants, f, vary=vary, window=args.window,
                 force=args.force if args.acceleration is None else None, acceleration=args.acceleration,
                 tool_mass=args.tool_mass, chunks=chunks, progress=progress, quantity=args.quantity or "powers")


def _standalone(argv: list[str] | None = None) -> int:
    """``python -m harmonic.cli.study``: one-line message on stderr and exit status 2 for user errors."""
    try:
        return main(argv)
    except HarmonicError as exc:
        print(error_line(exc), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(_standalone())
