"""Writing a model file: :func:`save_model`, atomic (a temporary file in the same directory, then renamed)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import ModelError
from .io import publish
from .model import Model
from .modelfile import to_toml

__all__ = ["save_model"]


def save_model(model: Model, path: str | os.PathLike) -> Path:
    """Write a Model as a model file (:func:`to_toml`), atomically: the file is whole or unchanged.

    Returns the path. The file reads back with :func:`harmonic.load` to the
    identical parameters (with the same ``tool_mass``).

    Examples
    --------
    >>> import harmonic, tempfile, os
    >>> m = harmonic.load("iso10068-z", tool_mass=0.0).with_parameters(**{"z1-z2.k": 1.0 / 3.0})
    >>> p = save_model(m, os.path.join(tempfile.mkdtemp(), "fitted.toml"))
    >>> harmonic.load(p, tool_mass=0.0).parameters() == m.parameters()
    True
    """
    if not isinstance(model, Model):
        raise ModelError(f"save_model needs a Model, got {type(model).__name__}")
    path = Path(path)
    if path.suffix != ".toml":
        raise ModelError(f"model file {str(path)!r} must end in .toml")
    if not path.parent.is_dir():
        raise ModelError(f"model file {str(path)!r}: the directory {str(path.parent)!r} does not exist")
    text = to_toml(model)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        publish(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path
