"""``harmonic reproduce``: regenerate the paper reproduction report (markdown and figures).

Runs :func:`harmonic.reports.paper.reproduce`: Tables 4 and 5 (paper vs 300 s window vs
steady state), Fig. 3-5 redrawn, the ranges stated in the paper's section 4 and
dense sweeps to 1 kHz.

Examples
--------
>>> from harmonic.cli import build_parser
>>> build_parser().parse_args(["reproduce"]).out
'reports'
"""

from __future__ import annotations

from .options import FORMAT

__all__ = ["add_parser", "run"]

HELP = "regenerate the paper reproduction report (markdown + figures)"


def add_parser(sub):
    """Add ``reproduce`` to the subparsers ``sub`` of ``harmonic``; return its parser."""
    p = sub.add_parser(
        "reproduce", help=HELP,
        description="Regenerate the paper reproduction report: Tables 4 and 5 (paper vs 300 s window vs "
                    "steady state), Fig. 3-5 redrawn, the ranges stated in section 4, dense sweeps to 1 kHz.",
        epilog="example:\n  harmonic reproduce --out reports/", formatter_class=FORMAT)
    p.add_argument("--out", default="reports", metavar="DIR",
                   help="directory of paper-reproduction.md; figures go to DIR/figures (default: reports)")
    return p


def run(args) -> int:
    """Run a parsed ``harmonic reproduce``; return 0."""
    from ..reports.paper import reproduce

    path = reproduce(args.out, progress=lambda text: print(text, flush=True))
    print(f"wrote {path}")
    return 0
