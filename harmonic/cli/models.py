"""``harmonic models``: the catalog of built-in models (name, points, drive point, source).

Examples
--------
>>> import argparse
>>> run(argparse.Namespace())  # doctest: +ELLIPSIS
name         points  drive  model
dong2007-v1       4  z4     Dong et al. (2007), variant I *
...
0
"""

from __future__ import annotations

from .options import FORMAT

__all__ = ["add_parser", "run"]

HELP = "list the built-in models (name, points, drive, source)"


def add_parser(sub):
    """Add ``models`` to the subparsers ``sub`` of ``harmonic``; return its parser."""
    return sub.add_parser("models", help=HELP, description="List the catalog of built-in models.",
                          epilog="example:\n  harmonic models", formatter_class=FORMAT)


def run(args) -> int:
    """Print the catalog; return 0."""
    from ..catalog import PAPER, load, names

    rows = [(name, load(name)) for name in names()]
    width = max(len(n) for n, _ in rows)
    print(f"{'name':<{width}}  points  drive  model")
    for name, m in rows:
        star = " *" if name in PAPER else ""
        print(f"{name:<{width}}  {m.n:>6}  {m.drive:<5}  {m.name}{star}")
        print(f"{'':<{width}}  source: {m.source}")
    print("* in the paper's study (--variants all)")
    return 0
