"""``harmonic sweep``: RMS powers over frequency and variants, written to ``.nc``, ``.csv`` or ``.zarr``.

:func:`run` sizes the frequency grid before allocating it, sweeps (in pieces
with a progress bar on a terminal when it takes more than about 2 s), prints
the peak total power per variant and writes the Dataset through
:func:`harmonic.io.write` (atomic: an interrupted run leaves the old file).
A force-driven sweep to ``.nc`` in one piece (the default run) never builds the
Dataset: :func:`harmonic.sweep.sweep_arrays` computes the arrays and
:func:`harmonic.io.write_arrays` writes the same file from them, so neither
xarray nor pandas is imported (about half of the command's time).

Examples
--------
>>> from harmonic.cli import build_parser
>>> build_parser().parse_args(["sweep", "--frequencies", "16", "90"]).out
'sweep.nc'
"""

from __future__ import annotations

import sys

from .options import (FORMAT, add_frequency_options, add_model_options, bar_wanted, excitation_text, frequency_grid,
                      inputs_of, mass_text, measure_text, warn_window)
from .signals import hold_signals

__all__ = ["add_parser", "run", "swept", "resolve"]

HELP = "RMS powers over frequency and variants, written to .nc or .csv"


def add_parser(sub):
    """Add ``sweep`` to the subparsers ``sub`` of ``harmonic``; return its parser."""
    p = sub.add_parser(
        "sweep", help=HELP,
        description="Sweep the RMS power of inertia, loss and elasticity at every point of the models over "
                    "frequency. Without options: the paper's study (iso10068-z and dong2007-v1..v4, force "
                    "200 N, tool mass 6 kg), steady state, 1000 log-spaced frequencies from 1 to 1000 Hz, "
                    "written to sweep.nc.",
        epilog="examples:\n"
               "  harmonic sweep --variants all\n"
               "  harmonic sweep --frequencies 16 30 60 90 --window 300 --out paper.csv\n"
               "  harmonic sweep --variants iso10068-z,my-model.toml --fmin 5 --fmax 500 --points 200\n"
               "  harmonic sweep --fmin 10 --fmax 100 --points 91 --linear --out linear.nc\n"
               "  harmonic sweep --variants iso10068-z --tool-mass 0 --acceleration 10rms   # prescribed handle motion",
        formatter_class=FORMAT)
    add_model_options(p, acceleration=True)
    add_frequency_options(p)
    p.add_argument("--out", default="sweep.nc", metavar="PATH",
                   help="output file; the suffix chooses the format: .nc (NetCDF, lossless) or .csv "
                        "(tidy table) (default: sweep.nc)")
    return p


#: Seconds per (variant, frequency), measured on the development machine, to decide when a bar is worth it.
_COST = {"steady": 1.5e-6, "window": 2e-5}

#: Fewest frequencies in one piece of a steady sweep shown with a bar (each piece pays the kernel's fixed cost).
_MIN_PIECE = 50_000


def swept(args, models, f):
    """``sweep(models, f)``, in pieces with a tqdm bar on stderr when it may take more than about 2 s."""
    import numpy as np

    from ..sweep import sweep

    kw = dict(force=args.force, tool_mass=args.tool_mass, window=args.window,
              acceleration=getattr(args, "acceleration", None))
    pieces = _pieces(args, len(models), f)
    if not pieces:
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


def resolve(args):
    """The models of ``--variants`` with ``--tool-mass``."""
    from ..sweep import resolve_variants

    return resolve_variants(args.variants, tool_mass=args.tool_mass)


def _fast(args, models, f, target) -> bool:
    """Whether this sweep is computed and written as plain arrays (no xarray, no pandas: about 0.5 s less).

    A force-driven sweep to ``.nc`` computed in one piece (no progress bar); the
    others (``--acceleration``, ``.csv``, ``.zarr``, sweeps long enough for a bar)
    go through the Dataset.
    """
    return (getattr(args, "acceleration", None) is None and target.suffix.lower() == ".nc"
            and not _pieces(args, len(models), f))


def _pieces(args, nmodels: int, f) -> int:
    """How many pieces :func:`swept` sweeps in (0: one call, no bar)."""
    per = _COST["steady" if args.window is None else "window"] * nmodels
    pieces = int(min(f.size * per / 0.5, 50))          # about half a second each
    if args.window is None:
        pieces = min(pieces, f.size // _MIN_PIECE)         # each piece big enough for the compiled kernel
    if not bar_wanted(args) or f.size * per < 2.0 or pieces < 2:
        return 0
    return pieces


def _table(variants, frequency, total) -> None:
    """Print the peak total power per variant: ``variants`` (V,), ``frequency`` (F,) [Hz], ``total`` (V, F) [W]."""
    import numpy as np

    width = max(8, *(len(str(v)) for v in variants))
    print(f"{'variant':<{width}}  {'peak total RMS power [W]':>24}  {'at [Hz]':>8}")
    for v, row in zip(variants, total):
        i = int(np.nanargmax(row))
        print(f"{str(v):<{width}}  {row[i]:>24.4g}  {frequency[i]:>8.4g}")


def run(args) -> int:
    """Run a parsed ``harmonic sweep``; return 0."""
    from .. import io

    target = io.check_target(args.out, inputs=inputs_of(args))
    models = resolve(args)
    f, how = frequency_grid(args, models)
    warn_window(args.window, f)
    from .overflow import sweep_overflow      # --force 1e200: an overflow, named as such (not a resonance)

    res = None
    if _fast(args, models, f, target):
        from ..sweep import sweep_arrays

        res = sweep_overflow(lambda: sweep_arrays(models, f, force=args.force, tool_mass=args.tool_mass,
                                                  window=args.window), args, models, f)
        values, save = res.variable, io.write_arrays
    if res is None or not res.finite:      # else, or at the edge of double precision: the Dataset, fully checked
        from .. import _xarray  # noqa: F401  (xarray with its dask checks made lazy, as for the other commands)

        res = sweep_overflow(lambda: swept(args, models, f), args, models, f)
        values, save = (lambda name: res[name].values), io.write
    print(f"swept {len(models)} variants x {f.size} frequencies ({how}), {measure_text(res)}, "
          f"{excitation_text(res)}, {mass_text(res)}")
    _table(values("variant"), values("frequency"), values("total"))
    kind = {".nc": "NetCDF; read with harmonic.io.read or xarray.open_dataset", ".csv": "CSV, tidy long form",
            ".zarr": "Zarr store; read with harmonic.io.read or xarray.open_zarr"}[target.suffix.lower()]
    sys.stdout.flush()
    before = _identity(target)
    try:
        save(res, target, progress=bar_wanted(args))
        hold_signals()                # the file is in place: what remains is to say so, and exit 0
    except KeyboardInterrupt as e:
        if not (getattr(e, "harmonic_written", None) or _identity(target) not in (before, None)):
            raise
        hold_signals()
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
