"""``python -m harmonic``: the same as the ``harmonic`` command.

Examples
--------
>>> import subprocess, sys
>>> subprocess.run([sys.executable, "-m", "harmonic", "models"], capture_output=True).returncode
0
"""

import sys

from .cli import main

__all__: list[str] = []

if __name__ == "__main__":
    sys.exit(main())
