"""``harmonic impedance``: the driving-point mechanical impedance per variant, as a table.

Prints the modulus [N s/m] and phase [deg] of ``F / V_drive`` (steady state,
:func:`harmonic.responses.responses`) for every variant at the nominal
one-third-octave centre frequencies 10-500 Hz (ISO 266; the ISO 10068 range) by
default, the tool mass 0 by default (the hand-arm alone, the ISO 10068
measurement set-up; the other commands default to the paper's 6 kg tool). ``--json``
prints the same as JSON; ``--out PATH`` writes the responses Dataset (``.nc`` with
the complex impedance, or the tidy ``.csv``) as well. The impedance of a linear
model does not depend on the force amplitude. Errors: one line on stderr, exit 2.

Examples
--------
>>> main(["--variants", "iso10068-z", "--frequencies", "16"])   # doctest: +NORMALIZE_WHITESPACE
driving-point impedance F/V, steady state, tool mass 0 kg: modulus [N s/m] / phase [deg]
  f [Hz]          iso10068-z
      16     208.6 /  22.52
0
"""

from __future__ import annotations

import argparse
import json
import sys

from ..quantities import THIRD_OCTAVES
from .options import FORMAT, Parser, add_quiet, add_tool_mass, guard, number, variants_help

__all__ = ["main", "build_parser"]


_EPILOG = """\
examples:
  harmonic impedance                                    # the paper's five systems, 10-500 Hz third octaves
  harmonic impedance --variants iso10068-x,iso10068-y,iso10068-z
  harmonic impedance --variants dong2007-v2 --tool-mass 6 --frequencies 16 30 60 90
  harmonic impedance --json
  harmonic impedance --variants iso10068-z --out impedance.csv
"""


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``harmonic impedance``.

    Examples
    --------
    >>> build_parser().parse_args([]).tool_mass
    0.0
    """
    p = Parser(prog="harmonic impedance", formatter_class=FORMAT, epilog=_EPILOG,
                description="Driving-point mechanical impedance F/V (modulus and phase) of every variant, "
                            "steady state, at the one-third-octave centres 10-500 Hz (the ISO 10068 range) "
                            "unless --frequencies is given.")
    p.add_argument("--variants", default="all", metavar="LIST",
                   help=variants_help())
    add_tool_mass(p, default=0.0)
    p.add_argument("--frequencies", type=number("--frequencies"), nargs="+", default=list(THIRD_OCTAVES),
                   metavar="HZ", help="frequencies [Hz] (default: the third-octave centres 10 ... 500)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--out", default=None, metavar="PATH",
                   help="also write the responses Dataset: .nc (NetCDF, the complex impedance) or .csv (tidy "
                        "table: impedance_modulus, impedance_phase, ...) (default: nothing written)")
    add_quiet(p)
    return p


def _run(args) -> int:
    import numpy as np

    from .. import io
    from ..responses import responses

    target = None if args.out is None else io.check_target(args.out)
    ds = responses(args.variants, args.frequencies, tool_mass=args.tool_mass)
    if target is not None:
        io.write(ds, target)
    z = ds.impedance.transpose("variant", "frequency").values
    mod, phase = np.abs(z), np.degrees(np.angle(z))
    variants = [str(v) for v in ds.variant.values]
    f = ds.frequency.values
    if args.json:
        print(json.dumps({"quantity": "driving-point impedance F/V", "tool_mass_kg": args.tool_mass,
                          "frequency_Hz": [float(x) for x in f], "units": {"modulus": "N s/m", "phase": "deg"},
                          "variants": {v: {"modulus": [round(float(x), 6) for x in mod[i]],
                                           "phase": [round(float(x), 6) for x in phase[i]]}
                                       for i, v in enumerate(variants)}}, indent=2))
        return 0
    width = max(17, *(len(v) for v in variants))
    print(f"driving-point impedance F/V, steady state, tool mass {args.tool_mass:g} kg: "
          "modulus [N s/m] / phase [deg]")
    print(f"{'f [Hz]':>8}" + "".join(f"  {v:>{width}}" for v in variants))
    for j, fj in enumerate(f):
        print(f"{fj:>8g}" + "".join(f"  {f'{mod[i, j]:.4g} / {phase[i, j]:6.2f}':>{width}}"
                                    for i in range(len(variants))))
    if target is not None:
        print(f"wrote {target}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``harmonic impedance`` on ``argv``; return the exit status (2 on a user mistake, one line on stderr)."""
    return guard(lambda: _run(build_parser().parse_args(argv)))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
