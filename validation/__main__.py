"""``python -m validation``: the same as ``harmonic validate`` (see :mod:`validation.cli`)."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
