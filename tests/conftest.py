"""Shared test settings.

On CI (``CI`` set) hypothesis runs derandomized, so a landing never depends on luck;
locally it explores new examples every run.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
