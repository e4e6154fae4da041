"""Gloves and resilient materials: a layer between the handle and the palm.

A glove (or a resilient handle cover, ISO 10819, ISO 13753) is modelled as a
spring ``k`` [N/m] and a viscous damper ``c`` [N s/m] in parallel between a new
point ``handle`` and the hand's former drive point (the palm). The handle carries
the tool mass and the glove's own outer mass ``mass`` [kg]; the force, or the
prescribed acceleration, acts on the handle. The hand's points keep their numbers;
``handle`` is point n + 1.

Transmissibility. With the force on the handle h, every row of ``D H = e_h``
other than h has no right-hand side, so the palm/handle ratio

    TR(f) = A_p / A_h = V_p / V_h = H_p / H_h

does not depend on the handle's own row, i.e. on the tool mass nor on the glove's
outer mass: a prescribed handle motion makes the handle mass irrelevant to what
reaches the palm (it only changes the force needed). For a one-mass hand
(mass m_h on a spring k_h and damper c_h to the ground) on the glove, row p reads
``(k_h + k - w^2 m_h + i w (c_h + c)) H_p = (k + i w c) H_h``, so

    TR(f) = (k + i w c) / (k + k_h - w^2 m_h + i w (c + c_h)),

the closed form the tests use. A glove's mass therefore cannot be fitted from a
transmissibility alone (its column of the Jacobian is zero; :func:`harmonic.fit`
warns); the gloved driving-point impedance at the handle does depend on it.

The palm/handle transmissibility and its spectrum-weighted value are in
:mod:`harmonic.glovetr`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .errors import HarmonicError
from .model import Element, Model, Point
from .modelwriter import GLOVE, HANDLE, glove_of   # the glove's structure (re-exported)

__all__ = ["with_glove", "glove_of", "HANDLE", "GLOVE"]


def with_glove(model: Model, *, k: float, c: float, mass: float = 0.0) -> Model:
    """The model holding the handle through a glove: a new point ``handle`` (n + 1) joined to the palm by k and c.

    Parameters
    ----------
    model : Model
        The hand-arm model; its drive point is the palm.
    k : float, keyword-only
        Glove stiffness [N/m], > 0 (the handle must be tied to the hand by a spring).
    c : float, keyword-only
        Glove damping coefficient [N s/m], >= 0.
    mass : float, keyword-only
        The glove's own outer mass on the handle side [kg], >= 0; it adds to the
        tool mass on the handle (a handle with no mass at all is refused).

    Returns
    -------
    Model
        Points: the hand's, then ``handle`` (mass ``mass``, segment ``hand-tool``);
        elements: the hand's, then ``glove`` between ``handle`` and the palm; drive
        ``handle``; the same tool mass (now on the handle).

    Examples
    --------
    >>> import harmonic
    >>> g = with_glove(harmonic.load("iso10068-z"), k=2e5, c=80.0, mass=0.05)
    >>> g.point_ids, g.drive, g.elements[-1].between
    (('z1', 'z2', 'z3', 'handle'), 'handle', ('handle', 'z3'))
    >>> g.parameters()["glove.k"], g.parameters()["handle.mass"]
    (200000.0, 0.05)
    """
    if not isinstance(model, Model):
        raise HarmonicError(f"with_glove needs a Model, got {type(model).__name__}")
    if HANDLE in model.point_ids:
        raise HarmonicError(f"with_glove: the model {model.id or model.name!r} already has a point {HANDLE!r} "
                            "(it wears a glove already)")
    if any(e.name == GLOVE for e in model.elements):
        raise HarmonicError(f"with_glove: the model {model.id or model.name!r} already has an element {GLOVE!r}")
    for name, value in (("k", k), ("c", c), ("mass", mass)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise HarmonicError(f"glove.{name} must be a number, got {value!r}")
        if not (math.isfinite(value) and value >= 0):
            raise HarmonicError(f"glove.{name} must be >= 0 and finite, got {value!r}")
    if k == 0:
        raise HarmonicError("glove.k must be > 0: a glove without a spring leaves the handle loose, got 0")
    if mass == 0 and model.tool_mass == 0:
        raise HarmonicError("glove.mass is 0 and tool_mass is 0: the handle needs a mass (the tool's or the "
                            "glove's own)")
    handle = Point(HANDLE, "Handle (glove outer side)", float(mass), "hand-tool")
    glove = Element((HANDLE, model.drive), float(k), float(c), GLOVE, "hand-tool")
    return dataclasses.replace(model, points=(*model.points, handle), elements=(*model.elements, glove),
                               drive=HANDLE, name=f"{model.name} with a glove", id=f"{model.id}+glove"
                               if model.id else "")
