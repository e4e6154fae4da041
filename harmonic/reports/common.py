"""What the report generators share: a text file published atomically.

Examples
--------
>>> import tempfile, os
>>> p = publish_text(os.path.join(tempfile.mkdtemp(), "r.md"), "# title\\n")
>>> open(p).read()
'# title\\n'
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["publish_text"]


def publish_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file next to it and :func:`harmonic.io.publish` (atomic)."""
    from ..io import publish

    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        publish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
