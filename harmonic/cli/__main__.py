"""``python -m harmonic.cli``: the same as the ``harmonic`` command.

Examples
--------
>>> import subprocess, sys
>>> subprocess.run([sys.executable, "-m", "harmonic.cli", "models"], capture_output=True).returncode
0
"""

import sys

from . import main

__all__: list[str] = []

if __name__ == "__main__":
    sys.exit(main())
