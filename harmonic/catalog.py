"""The built-in models, shipped as TOML files in ``harmonic/models/``.

They are read by the same loader as a user's model file
(:func:`harmonic.modelfile.read_model`).

- ``iso10068-x``, ``iso10068-y``, ``iso10068-z``: ISO 10068:1998, three points,
  Table 3 of Dobry & Hermann (2015), eq. 3.1.
- ``dong2007-v1`` ... ``dong2007-v4``: Dong et al. (2007), four points, Table 2,
  eq. 3.2, for the grip and push forces of Table 1.

``PAPER`` is the paper's study: ISO 10068 z and the four Dong variants.
"""

from __future__ import annotations

import functools
import os
from importlib import resources
from pathlib import Path

from .errors import HarmonicError
from .model import Model
from .modelfile import read_model

__all__ = ["names", "load", "PAPER", "REFERENCE", "DEFAULT_TOOL_MASS"]

#: The five systems compared in the paper, in the order of its tables.
PAPER = ("iso10068-z", "dong2007-v1", "dong2007-v2", "dong2007-v3", "dong2007-v4")

#: The paper's reference model (eq. 4.1, 4.8).
REFERENCE = "iso10068-z"

#: The paper's tool mass mN [kg], the default of :func:`load`.
DEFAULT_TOOL_MASS = 6.0


@functools.lru_cache(maxsize=1)
def _files() -> dict[str, Path]:
    root = resources.files("harmonic.models")
    return {Path(f.name).stem: Path(str(f)) for f in root.iterdir() if f.name.endswith(".toml")}


@functools.lru_cache(maxsize=64)
def _builtin(name: str, tool_mass: float) -> Model:
    """A catalog model, parsed once per tool mass (models are immutable, so sharing is safe)."""
    return read_model(_files()[name], tool_mass=tool_mass, id=name)


def names() -> list[str]:
    """Names of the built-in models, sorted.

    Examples
    --------
    >>> names()
    ['dong2007-v1', 'dong2007-v2', 'dong2007-v3', 'dong2007-v4', 'iso10068-x', 'iso10068-y', 'iso10068-z']
    """
    return sorted(_files())


def load(name_or_path: str | os.PathLike | Model, *, tool_mass: float = DEFAULT_TOOL_MASS) -> Model:
    """Load a catalog model by name, or a model file by path.

    Parameters
    ----------
    name_or_path : str or path-like or Model
        A catalog name (see :func:`names`), or the path of a TOML model file
        (anything with a ``.toml`` suffix or a path separator). A Model is
        returned with the given tool mass.
    tool_mass : float, keyword-only
        Tool mass lumped on the drive point [kg] (the paper: 6 kg).

    Examples
    --------
    >>> m = load("iso10068-z")
    >>> m.n, m.drive, m.labels[0]
    (3, 'z3', 'Arm-shoulder')
    >>> M, C, K = m.matrices()
    >>> float(M[2, 2])     # m3 + mN
    6.0299
    """
    if isinstance(name_or_path, Model):
        import dataclasses

        return dataclasses.replace(name_or_path, tool_mass=tool_mass)
    files = _files()
    key = str(name_or_path)
    if key in files:
        if isinstance(tool_mass, (int, float)) and not isinstance(tool_mass, bool):
            return _builtin(key, float(tool_mass))
        return read_model(files[key], tool_mass=tool_mass, id=key)   # reports the bad tool_mass
    if key.endswith(".toml") or os.sep in key or "/" in key or Path(key).exists():
        return read_model(key, tool_mass=tool_mass)
    raise HarmonicError(f"unknown variant {key!r}: not a catalog model ({', '.join(sorted(files))}) "
                        "nor a .toml model file")
