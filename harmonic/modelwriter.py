"""Writing a model file (TOML) from a Model: :func:`to_toml`; the glove's structure, :func:`glove_of`.

Nothing here imports :mod:`harmonic.model` (a Model is read through its
attributes), so :meth:`harmonic.Model.to_toml` can use it. The schema is
:mod:`harmonic.modelfile`'s; every number is written as its shortest exact decimal
(Python's ``repr``, a valid TOML float), so reading the file back gives the
identical parameters.
"""

from __future__ import annotations

import dataclasses
import json
import re

from ._version import __version__

__all__ = ["to_toml", "glove_of", "HANDLE", "GLOVE"]

#: Id of the handle point a glove adds (point n + 1).
HANDLE = "handle"
#: Name of the glove's element (spring and damper between the handle and the palm).
GLOVE = "glove"


def _string(text: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's)."""
    return json.dumps(text, ensure_ascii=False)


def _key(text: str) -> str:
    """A TOML key: bare when it may be, else quoted."""
    return text if _BARE.fullmatch(text) else _string(text)


def _number(x: float) -> str:
    """The shortest decimal that reads back to the same double (Python's repr is a valid TOML float)."""
    return repr(float(x))


_BARE = re.compile(r"[A-Za-z0-9_-]+")


def to_toml(model: Model) -> str:
    """The model file of a Model: ``read_model`` of it gives the identical parameters.

    A model made by :func:`harmonic.with_glove` is written as its hand and a
    ``[glove]`` table. Point and element ``source`` notes are not kept by a Model
    and are not written.

    Examples
    --------
    >>> import harmonic, tomllib
    >>> from harmonic.modelfile import parse_model
    >>> text = to_toml(harmonic.load("iso10068-z"))
    >>> print(text.splitlines()[3])
    drive = "z3"
    >>> parse_model(tomllib.loads(text)).parameters() == harmonic.load("iso10068-z").parameters()
    True
    """
    split = glove_of(model)
    hand, glove = split if split is not None else (model, None)
    lines = [f"# harmonic model file (written by harmonic {__version__}); tool mass when written: "
             f"{_number(model.tool_mass)} kg (pass tool_mass= to harmonic.load)",
             f"name = {_string(hand.name)}"]
    if hand.source:
        lines.append(f"source = {_string(hand.source)}")
    lines += [f"drive = {_string(hand.drive)}", ""]
    for p in hand.points:
        lines.append(f"[points.{_key(p.id)}]")
        lines += [f"label = {_string(p.label)}", f"mass = {_number(p.mass)}"]
        if p.segment is not None:
            lines.append(f"segment = {_string(p.segment)}")
        lines.append("")
    for e in hand.elements:
        lines += ["[[elements]]", f"between = [{_string(e.between[0])}, {_string(e.between[1])}]",
                  f"k = {_number(e.k)}", f"c = {_number(e.c)}"]
        if e.name != f"{e.between[0]}-{e.between[1]}":
            lines.append(f"name = {_string(e.name)}")
        if e.segment is not None:
            lines.append(f"segment = {_string(e.segment)}")
        lines.append("")
    if glove is not None:
        lines += ["[glove]", f"k = {_number(glove['k'])}", f"c = {_number(glove['c'])}",
                  f"mass = {_number(glove['mass'])}", ""]
    return "\n".join(lines)


def glove_of(model) -> tuple | None:
    """Split a model made by :func:`harmonic.with_glove` into the hand and the glove's ``{"k", "c", "mass"}``; else None.

    A model wears a glove when its drive point is the last point ``handle``, joined
    by the one element ``glove`` to another point and by nothing else.

    Examples
    --------
    >>> import harmonic
    >>> hand, glove = glove_of(harmonic.with_glove(harmonic.load("iso10068-z"), k=2e5, c=80.0))
    >>> hand == harmonic.load("iso10068-z"), glove
    (True, {'k': 200000.0, 'c': 80.0, 'mass': 0.0})
    """
    if model.drive != HANDLE or model.point_ids[-1] != HANDLE:
        return None
    attached = [e for e in model.elements if HANDLE in e.between]
    if len(attached) != 1 or attached[0].name != GLOVE or model.elements[-1] is not attached[0]:
        return None
    glove = attached[0]
    palm = glove.between[1] if glove.between[0] == HANDLE else glove.between[0]
    if palm == "ground":
        return None
    name = model.name.removesuffix(" with a glove")
    hand = dataclasses.replace(model, points=model.points[:-1], elements=model.elements[:-1], drive=palm, name=name,
                               id=model.id.removesuffix("+glove"))
    return hand, {"k": glove.k, "c": glove.c, "mass": model.points[-1].mass}
