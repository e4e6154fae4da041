"""``harmonic bench``: the performance benchmarks, run by :mod:`validation.benchmark`.

The arguments go unchanged to :func:`validation.benchmark.main`; if that module is
missing, one line on stderr and exit status 2.
"""

from __future__ import annotations

import sys

from .options import forward

__all__ = ["main"]

main = forward("validation.benchmark", "bench")

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
