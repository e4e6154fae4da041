"""``harmonic responses``: biodynamic responses and absorbed power over frequency, to a file.

:func:`main` parses the arguments (the frequency options of ``harmonic sweep``,
``--force`` or ``--acceleration``, ``--tool-mass``, ``--out``), runs
:func:`harmonic.responses.responses`, writes ``.nc`` (everything, complex values
encoded as :mod:`harmonic.io` does) or ``.csv`` (tidy,
:func:`harmonic.io.write`) and prints a short summary. Errors are
one line ``harmonic: error: ...`` on stderr with exit status 2, and nothing is
written.

Examples
--------
>>> main(["--acceleration", "0", "--out", "x.nc"])
2
"""

from __future__ import annotations

import argparse
import sys

from .options import (FORMAT, Parser, add_excitation_options, add_frequency_options, add_quiet, add_tool_mass,
                      excitation_text, frequency_grid, guard, inputs_of, number, variants_help)

__all__ = ["main", "build_parser", "run"]

_EPILOG = """\
examples:
  harmonic responses                                   # the paper's five systems, 1-1000 Hz, writes responses.nc
  harmonic responses --variants iso10068-z --tool-mass 0 --acceleration 10rms --fmin 10 --fmax 500
  harmonic responses --frequencies 16 30 60 90 --out paper.csv
  harmonic plot responses.nc                           # impedance, apparent mass, absorbed power per segment

quantities (see harmonic.responses): driving-point impedance F/V [N s/m] and apparent mass F/A [kg]
(complex), velocity, acceleration and transmissibility of every point, input power and the power absorbed
in every element's damper and body segment [W] (time means), every row's energy terms (.nc only).
"""


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``harmonic responses``.

    Examples
    --------
    >>> a = build_parser().parse_args(["--acceleration", "9.81peak", "--frequencies", "16"])
    >>> a.acceleration, a.force, a.frequencies, a.out
    (9.81, None, [16.0], 'responses.nc')
    """
    p = Parser(prog="harmonic responses", formatter_class=FORMAT, epilog=_EPILOG,
                description="Biodynamic responses of the models over frequency, steady state: driving-point "
                            "impedance and apparent mass, transmissibility, input power and the power absorbed "
                            "in every element and body segment, and every row of the energy equation. Without "
                            "options: the paper's five systems, 200 N, tool mass 6 kg, 1000 log-spaced "
                            "frequencies from 1 to 1000 Hz, written to responses.nc.")
    p.add_argument("--variants", default="all", metavar="LIST",
                   help=variants_help())
    add_excitation_options(p)
    add_tool_mass(p, default=6.0)
    add_frequency_options(p)
    p.add_argument("--out", default="responses.nc", metavar="PATH",
                   help="output file: .nc (NetCDF, everything) or .csv (tidy table) (default: responses.nc)")
    add_quiet(p)
    return p


def run(args) -> int:
    """Run a parsed ``harmonic responses`` command (see :func:`main`)."""
    import numpy as np

    from .. import io
    from ..responses import check_responses_size, responses
    from ..sweep import resolve_variants

    target = io.check_target(args.out, inputs=inputs_of(args))
    models = resolve_variants(args.variants, tool_mass=args.tool_mass)
    f, how = frequency_grid(args, sizer=lambda n: check_responses_size(models, n))
    from .overflow import amplitude_of, blame_overflow

    a = amplitude_of(args)
    kw = a.pop("kw")
    ds = blame_overflow(lambda: responses(args.variants, f, **kw(a["value"]), tool_mass=args.tool_mass), **a,
                        probe=lambda x: responses(args.variants, f, **kw(x), tool_mass=args.tool_mass))
    exc = excitation_text(ds)
    print(f"responses of {ds.sizes['variant']} variants x {f.size} frequencies ({how}), steady state, {exc}, "
          f"tool mass {args.tool_mass:g} kg")
    width = max(8, *(len(str(v)) for v in ds.variant.values))
    print(f"{'variant':<{width}}  {'peak input power [W]':>20}  {'at [Hz]':>8}  "
          "absorbed over the sweep: shoulder-arm / elbow-forearm-wrist / hand-tool [%]")
    freq = ds.frequency.values
    for v in ds.variant.values:
        p = ds.input_power.sel(variant=v).values
        i = int(np.nanargmax(p))
        seg = ds.absorbed_segment.sel(variant=v).sum("frequency", min_count=1).values
        share = " / ".join("-" if np.isnan(x) else f"{100 * x / np.nansum(seg):.1f}" for x in seg)
        print(f"{str(v):<{width}}  {p[i]:>20.4g}  {freq[i]:>8.4g}  {share}")
    sys.stdout.flush()               # a full or closed stdout fails here, before the file is published
    io.write(ds, target)
    print(f"wrote {target}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``harmonic responses`` on ``argv``; return the exit status (2 on a user mistake, one line on stderr)."""
    return guard(lambda: run(build_parser().parse_args(argv)))

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
