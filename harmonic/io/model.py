"""Writing a model file: :func:`save_model`, atomic (a temporary file in the same directory, then renamed)."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import ModelError
from ..model import Model
from ..modelfile import to_toml
from .atomic import publish_file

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

    def fill(tmp):
        with open(tmp, "w", encoding="utf-8") as handle:
            handle.write(text)

    return publish_file(path, fill)
