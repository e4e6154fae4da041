"""``harmonic validate``: the time-domain cross-check of the closed forms, run by :mod:`validation.cli`.

The arguments go unchanged to :func:`validation.cli.main` (if that module is
missing: one line on stderr and exit status 2).

Examples
--------
>>> main(["--bogus"])
2
"""

from __future__ import annotations

import sys

from .options import forward

__all__ = ["main"]

main = forward("validation.cli", "validate")

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
