"""``harmonic fit``: fit a model's parameters to measured curves (CSV), write the fitted model file and a figure.

Prints the fitted parameters with their standard errors, the fit quality per curve
(RMS modulus error [dB] and phase error [deg]) and how the search converged;
identifiability and bound warnings go to stderr as ``harmonic: warning: ...``.
``--out`` writes the fitted model as a model file (atomically: complete, or the
previous file untouched), ``--plot`` a figure of data against the fitted model.
Errors: one line on stderr, exit 2; an interrupted run exits 130 and leaves any
previous output as it was.

Examples
--------
>>> import os, tempfile, numpy as np, harmonic
>>> from harmonic.fitkernel import model_curve
>>> d = tempfile.mkdtemp(); p = os.path.join(d, "z.csv")
>>> f = np.array(harmonic.quantities.THIRD_OCTAVES)
>>> z = model_curve(harmonic.load("iso10068-z", tool_mass=0.0), "impedance", f)
>>> _ = open(p, "w").write("frequency,real,imag\\n" + "".join(f"{a},{b.real},{b.imag}\\n" for a, b in zip(f.tolist(), z.tolist())))
>>> main([p, "--model", "iso10068-z", "--free", "z2-z3.k,z2-z3.c", "--out", os.path.join(d, "fitted.toml")])
... # doctest: +ELLIPSIS
fit of iso10068-z to 1 curve (18 frequencies), 2 free parameters, tool mass 0 kg
  parameter      value        stderr
  z2-z3.k        5335 ...
  z2-z3.c        227.5 ...
  z: RMS error ... dB, ... deg (impedance)
converged: ...
wrote .../fitted.toml
0
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from .options import FORMAT, Parser, guard, number

__all__ = ["main", "build_parser"]

_EPILOG = """\
examples:
  harmonic fit z.csv --model iso10068-z --free z1.mass,z1-z2.k,z2-z3.k,z2-z3.c --out fitted.toml --plot fit.png
  harmonic fit z.csv tr.csv --quantity impedance,transmissibility:z2 --model dong2007-v1 --free all
  harmonic fit tr.csv --model gloved.toml --free glove.k,glove.c --quantity transmissibility:z3 --starts global
CSV: frequency,modulus,phase (phase in degrees unless the header says 'phase [rad]') or frequency,real,imag;
units in brackets in the header, default Hz and SI (N s/m, kg, 1).
"""


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``harmonic fit``.

    Examples
    --------
    >>> a = build_parser().parse_args(["z.csv", "--model", "iso10068-z", "--free", "z1.mass"])
    >>> a.quantity, a.tool_mass, a.starts
    ('impedance', 0.0, '16')
    """
    p = Parser(prog="harmonic fit", formatter_class=FORMAT, epilog=_EPILOG,
                description="Fit the free parameters of a model to measured driving-point impedance, apparent mass "
                            "or transmissibility (log-modulus and phase residual, analytic Jacobian, multi-start "
                            "Levenberg-Marquardt in log space within bounds).")
    p.add_argument("data", nargs="+", metavar="DATA.csv", help="measured curves (fitted jointly)")
    p.add_argument("--model", required=True, metavar="MODEL", help="catalog name or .toml model file to start from")
    p.add_argument("--free", required=True, metavar="LIST",
                   help="comma list of parameter names (as 'harmonic models' and Model.parameters() spell them: "
                        "z1.mass, z1-z2.k, ...), or 'all' for every body parameter")
    p.add_argument("--quantity", default="impedance", metavar="LIST",
                   help="impedance, apparent_mass or transmissibility:<point id>; one, or one per DATA file "
                        "(default: impedance)")
    p.add_argument("--weights", default=None, metavar="LIST",
                   help="weight of each DATA file's residuals (log-modulus and phase alike), comma list (default 1)")
    p.add_argument("--starts", default="16", metavar="N|global",
                   help="number of starts (1: a local fit from the model's values) or 'global' (differential "
                        "evolution first) (default: 16)")
    p.add_argument("--tool-mass", type=number("--tool-mass", allow_zero=True), default=0.0, metavar="KG",
                   help="tool mass on the drive point [kg] (default: 0, the hand alone as ISO 10068 measures it)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts (default: 0)")
    p.add_argument("--out", default=None, metavar="FITTED.toml", help="write the fitted model file")
    p.add_argument("--plot", default=None, metavar="FIT.png", help="write a figure of data against the fitted model")
    p.add_argument("--progress", action="store_true", help="show a progress bar")
    return p


def _target(path: str | None, suffixes: tuple[str, ...], option: str) -> Path | None:
    from ..errors import HarmonicError

    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise HarmonicError(f"{option} {path!r}: the file name must end in {' or '.join(suffixes)}")
    if not p.parent.is_dir():
        raise HarmonicError(f"{option} {path!r}: the directory {str(p.parent)!r} does not exist")
    if not os.access(p.parent, os.W_OK):
        raise HarmonicError(f"{option} {path!r}: the directory {str(p.parent)!r} is not writable")
    if p.is_dir():
        raise HarmonicError(f"{option} {path!r} is a directory")
    return p


def _lists(args, n: int):
    from ..errors import HarmonicError

    quantities = [q.strip() for q in args.quantity.split(",")]
    if len(quantities) == 1:
        quantities *= n
    if len(quantities) != n:
        raise HarmonicError(f"--quantity: {len(quantities)} quantities for {n} DATA files (give one, or one per file)")
    weights = None
    if args.weights is not None:
        try:
            weights = [float(w) for w in args.weights.split(",")]
        except ValueError:
            raise HarmonicError(f"--weights must be numbers, got {args.weights!r}") from None
        if len(weights) == 1:
            weights *= n
        if len(weights) != n:
            raise HarmonicError(f"--weights: {len(weights)} weights for {n} DATA files")
    return quantities, weights


def _run(args) -> int:
    from ..catalog import load
    from ..errors import HarmonicError

    out = _target(args.out, (".toml",), "--out")
    figure = _target(args.plot, (".png", ".pdf", ".svg"), "--plot")
    starts = args.starts if args.starts == "global" else _int(args.starts)
    model = load(args.model, tool_mass=args.tool_mass)
    free = [k for k in model.parameters() if k != "tool_mass"] if args.free.strip() == "all" else args.free
    quantities, weights = _lists(args, len(args.data))
    names = [Path(d).stem for d in args.data]
    if len(set(names)) != len(names):
        names = [f"{Path(d).stem}_{i + 1}" for i, d in enumerate(args.data)]
    data = dict(zip(names, args.data))
    import warnings

    from ..fit import FitWarning, fit

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FitWarning)
        res = fit(model, data, free=free, quantity=dict(zip(names, quantities)),
                  weights=None if weights is None else dict(zip(names, weights)), starts=starts,
                  progress=args.progress, seed=args.seed)
    values = [*res.parameters.values(), res.cost]
    if not all(math.isfinite(v) for v in values):
        raise HarmonicError("the fit produced a non-finite parameter or cost; nothing written")
    nf = sum(int(res.residual[f"{n}_measured"].notnull().sum()) for n in names)
    print(f"fit of {model.id or model.name} to {len(names)} curve{'s' if len(names) > 1 else ''} ({nf} frequencies), "
          f"{len(res.parameters)} free parameters, tool mass {model.tool_mass:g} kg")
    width = max(12, *(len(k) for k in res.parameters))
    print(f"  {'parameter':<{width}}  {'value':<12}  stderr")
    for k, v in res.parameters.items():
        print(f"  {k:<{width}}  {v:<12.6g}  {res.stderr[k]:.3g}")
    for n, (db, deg) in res.quality().items():
        print(f"  {n}: RMS error {db:.3g} dB, {deg:.3g} deg ({res.residual.attrs[f'{n}_quantity']})")
    print(res.message)
    for w in caught:
        print(f"harmonic: warning: {w.message}", file=sys.stderr)
    if out is not None:
        from ..io.model import save_model

        print(f"wrote {save_model(res.model, out)}")
    if figure is not None:
        import numpy as np

        from ..fitkernel import model_curve
        from ..plot.fit import save_fit_figure

        f = res.residual.frequency.values
        dense = np.geomspace(f.min() / 1.25, f.max() * 1.25, 300)
        curves = {}
        for n in names:
            kind, _, point = res.residual.attrs[f"{n}_quantity"].partition(":")
            j = res.model.point_ids.index(point) if point else None
            curves[n] = (dense, model_curve(res.model, kind, dense, point=j))
        save_fit_figure(res.residual, figure, model_curve=curves, title=f"{model.id or model.name}: fit")
        print(f"wrote {figure}")
    return 0


def _int(text: str) -> int:
    from ..errors import HarmonicError

    try:
        n = int(text)
    except ValueError:
        raise HarmonicError(f"--starts must be a whole number or 'global', got {text!r}") from None
    return n


def main(argv: list[str] | None = None) -> int:
    """Run ``harmonic fit`` on ``argv``; return the exit status (2 on a user mistake, one line on stderr)."""
    return guard(lambda: _run(build_parser().parse_args(argv)))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
