"""Shared test settings.

On CI (``CI`` set) hypothesis runs derandomized, so a landing never depends on luck;
locally it explores new examples every run.
"""

import os

from hypothesis import settings

# ci: the same examples on every run and machine (derandomized, no example database carried over), no deadline
# (a loaded or slower machine must not fail a property by its speed). .ci/run sets CI.
settings.register_profile("ci", derandomize=True, database=None, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def pytest_collection_modifyitems(items):
    """Every doctest is ``portable``: its expected output was written on another machine."""
    from _pytest.doctest import DoctestItem

    for item in items:
        if isinstance(item, DoctestItem):
            item.add_marker("portable")
