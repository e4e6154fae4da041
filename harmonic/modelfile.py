"""Reading model files (TOML) into :class:`~harmonic.model.Model`.

The built-in catalog and a user's model files go through this same loader.

Schema::

    name = "Dong et al. (2007), variant I"      # required
    source = "where the numbers come from"      # optional
    drive = "z4"                                # required: the point the force acts on

    [points.z1]                                 # one table per point, in order 1..n
    label = "Upper arm-shoulder"                # required
    mass = 5.854                                # required, kg, > 0
    segment = "shoulder-arm"                    # optional: shoulder-arm,
                                                #   elbow-forearm-wrist, hand-tool
    source = "Table 2, m1"                      # optional

    [[elements]]                                # spring and damper in parallel
    between = ["ground", "z1"]                  # required: two point ids or "ground"
    k = 13740                                   # required, N/m, >= 0
    c = 107.07                                  # required, N s/m, >= 0
    name = "ground-z1"                          # optional id, default "a-b"
    segment = "shoulder-arm"                    # optional: the segment its absorbed
                                                #   power counts in (default rule:
                                                #   harmonic.quantities.element_segments)
    source = "Table 2, k1, c1"                  # optional

    [glove]                                     # optional: the hand holds the handle
    k = 2.0e5                                   #   through a glove (harmonic.with_glove):
    c = 80.0                                    #   N/m, N s/m; point "handle" is added
    mass = 0.0                                  #   last, the drive moves to it; kg

Unknown keys are errors, so a typo never passes silently. :func:`to_toml` writes a
Model in this schema (every number as its shortest exact decimal, so
:func:`read_model` gives back the identical parameters); :func:`harmonic.save_model`
writes it to a file atomically. The tool mass is not part of a model file: it is the
``tool_mass`` of :func:`harmonic.load` (the file records it in a comment).
"""

from __future__ import annotations

import dataclasses
import os
import stat
from pathlib import Path

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

from .errors import ModelError
from .model import Element, Model, Point
from .modelwriter import to_toml   # the writer of this schema (re-exported)

__all__ = ["read_model", "parse_model", "to_toml", "MAX_BYTES"]

_TOP = {"name", "source", "drive", "points", "elements", "description", "glove"}
_GLOVE = {"k", "c", "mass", "source"}
_POINT = {"label", "mass", "segment", "source"}
_ELEMENT = {"between", "k", "c", "name", "segment", "source"}


def _unknown(keys, allowed, where):
    extra = sorted(set(keys) - allowed)
    if extra:
        raise ModelError(f"{where}: unknown key {extra[0]!r} (allowed: {', '.join(sorted(allowed))})")


def _require(table, key, where):
    if key not in table:
        raise ModelError(f"{where}.{key} is missing" if where else f"{key} is missing")
    return table[key]


def _element_id(e: dict, i: int) -> str:
    """How errors name an element: its ``name``, else ``a-b`` from its ends, else ``#i`` (1-based position)."""
    name = e.get("name")
    if isinstance(name, str) and name:
        return name
    between = e.get("between")
    if isinstance(between, list) and len(between) == 2 and all(isinstance(b, str) for b in between):
        return f"{between[0]}-{between[1]}"
    return f"#{i + 1}"


def parse_model(data: dict, *, tool_mass: float = 6.0, id: str = "", path: str | None = None) -> Model:
    """Build a model from the parsed TOML tables (see the module docstring for the schema)."""
    _unknown(data, _TOP, "model file")
    name = _require(data, "name", "")
    if not isinstance(name, str):
        raise ModelError(f"name must be a string, got {name!r}")
    drive = _require(data, "drive", "")
    if not isinstance(drive, str):
        raise ModelError(f"drive must be a point id string, got {drive!r}")
    points_table = _require(data, "points", "")
    if not isinstance(points_table, dict) or not points_table:
        raise ModelError("points must be one or more tables [points.<id>]")
    points = []
    for pid, p in points_table.items():
        where = f"points.{pid}"
        if not isinstance(p, dict):
            raise ModelError(f"{where} must be a table with label and mass, got {p!r}")
        _unknown(p, _POINT, where)
        label = _require(p, "label", where)
        if not isinstance(label, str):
            raise ModelError(f"{where}.label must be a string, got {label!r}")
        points.append(Point(pid, label, _require(p, "mass", where), p.get("segment")))
    elements_list = data.get("elements", [])
    if not isinstance(elements_list, list):
        raise ModelError("elements must be an array of tables [[elements]]")
    elements = []
    for i, e in enumerate(elements_list):
        if not isinstance(e, dict):
            raise ModelError(f"elements.#{i + 1} must be a table, got {e!r}")
        where = f"elements.{_element_id(e, i)}"
        _unknown(e, _ELEMENT, where)
        between = _require(e, "between", where)
        if not (isinstance(between, list) and len(between) == 2 and all(isinstance(b, str) for b in between)):
            raise ModelError(f"{where}.between must be two point ids, got {between!r}")
        elements.append(Element(tuple(between), _require(e, "k", where), _require(e, "c", where),
                                e.get("name", ""), e.get("segment")))
    model = Model(name=name, drive=drive, points=tuple(points), elements=tuple(elements),
                  tool_mass=tool_mass, source=str(data.get("source", "")), id=id, path=path)
    if "glove" not in data:
        return model
    glove = data["glove"]
    if not isinstance(glove, dict):
        raise ModelError(f"glove must be a table [glove] with k, c and mass, got {glove!r}")
    _unknown(glove, _GLOVE, "glove")
    from .glove import with_glove

    gloved = with_glove(model, k=_require(glove, "k", "glove"), c=_require(glove, "c", "glove"),
                        mass=glove.get("mass", 0.0))
    return dataclasses.replace(gloved, id=id, path=path)


#: Largest model file read [bytes]; the built-in models are about 2 kB.
MAX_BYTES = 1_000_000


def _read_text(path: Path) -> str:
    """The text of a model file: a regular file (not a FIFO or device) of at most :data:`MAX_BYTES`, UTF-8."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))     # a FIFO must not block the open
    except FileNotFoundError:
        raise ModelError(f"model file {str(path)!r} not found") from None
    except OSError as exc:
        raise ModelError(f"model file {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise ModelError(f"model file {str(path)!r} is a directory")
        if not stat.S_ISREG(info.st_mode):
            raise ModelError(f"model file {str(path)!r} is not a regular file (a FIFO, socket or device)")
        if info.st_size > MAX_BYTES:
            raise ModelError(f"model file {str(path)!r} is {info.st_size} bytes, more than the {MAX_BYTES} bytes "
                             "a model file may have")
        with os.fdopen(os.dup(fd), "rb") as handle:
            raw = handle.read(MAX_BYTES + 1)
    except OSError as exc:
        raise ModelError(f"model file {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if len(raw) > MAX_BYTES:
        raise ModelError(f"model file {str(path)!r} is more than the {MAX_BYTES} bytes a model file may have")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"model file {str(path)!r} is not UTF-8 text (byte {exc.start})") from None


def read_model(path: str | os.PathLike, *, tool_mass: float = 6.0, id: str | None = None) -> Model:
    """Read and validate a model file.

    Errors (a missing file, not a regular file, more than :data:`MAX_BYTES`, a
    TOML syntax error with its line, nesting too deep, a bad value) are raised as
    :class:`~harmonic.errors.ModelError` with a one-line message that starts with
    the file name. Fields are named ``points.<id>.<key>`` and
    ``elements.<id>.<key>``, the element id being its ``name``, else ``a-b`` from
    its ends, else ``#<position>``.

    Examples
    --------
    >>> read_model("/dev/zero")
    Traceback (most recent call last):
    ...
    harmonic.errors.ModelError: model file '/dev/zero' is not a regular file (a FIFO, socket or device)
    """
    path = Path(path)
    text = _read_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{path.name}: TOML syntax error: {str(exc).splitlines()[0]}") from None
    except RecursionError:
        raise ModelError(f"{path.name}: TOML nested too deeply (a model file has two levels of tables)") from None
    try:
        return parse_model(data, tool_mass=tool_mass, id=id if id is not None else path.stem, path=str(path))
    except ModelError as exc:
        raise ModelError(f"{path.name}: {exc}") from None
