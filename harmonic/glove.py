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

Spectrum-weighted transmissibility (ISO 10819 practice). For a tool spectrum of
band accelerations ``a_b`` at band centres ``f_b`` and the ISO 5349-1 weighting
``Wh`` (:func:`harmonic.wh`),

    TR_s = sqrt(sum_b (a_b |Wh(f_b)| |TR(f_b)|)^2) / sqrt(sum_b (a_b |Wh(f_b)|)^2),

the Wh-weighted RMS palm acceleration over the Wh-weighted RMS handle acceleration
(bands are uncorrelated, so their mean squares add).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .errors import HarmonicError
from .model import Element, Model, Point

__all__ = ["with_glove", "glove_of", "glove_transmissibility", "Spectrum", "FLAT_M", "FLAT_H", "THIRD_OCTAVE_CENTRES",
           "HANDLE", "GLOVE"]

#: Id of the handle point a glove adds (point n + 1).
HANDLE = "handle"
#: Name of the glove's element (spring and damper between the handle and the palm).
GLOVE = "glove"

#: Nominal one-third-octave band centres 25-1600 Hz [Hz] (ISO 266).
THIRD_OCTAVE_CENTRES = (25.0, 31.5, 40.0, 50.0, 63.0, 80.0, 100.0, 125.0, 160.0, 200.0, 250.0, 315.0, 400.0, 500.0,
                        630.0, 800.0, 1000.0, 1250.0, 1600.0)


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


def glove_of(model: Model) -> tuple[Model, dict] | None:
    """Split a model made by :func:`with_glove` into the hand and the glove's ``{"k", "c", "mass"}``; else None.

    A model wears a glove when its drive point is the last point ``handle``, joined
    by the one element ``glove`` to another point and by nothing else.

    Examples
    --------
    >>> import harmonic
    >>> hand, glove = glove_of(with_glove(harmonic.load("iso10068-z"), k=2e5, c=80.0))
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


@dataclass(frozen=True)
class Spectrum:
    """A tool vibration spectrum: band centre frequencies [Hz] and band RMS accelerations [m/s^2].

    Parameters
    ----------
    frequency : tuple of float
        Band centre frequencies [Hz], > 0, distinct.
    acceleration : tuple of float
        Unweighted RMS acceleration of each band [m/s^2], >= 0, not all 0.
    label : str
        What the spectrum is and where its values come from.
    """

    frequency: tuple
    acceleration: tuple
    label: str = ""

    def __post_init__(self):
        from .sweep import check_frequency

        f = check_frequency(self.frequency)
        try:
            a = np.atleast_1d(np.asarray(self.acceleration, dtype=float))
        except (TypeError, ValueError):
            raise HarmonicError(f"Spectrum.acceleration must be numbers in m/s^2, got {self.acceleration!r}") from None
        if a.shape != f.shape:
            raise HarmonicError(f"Spectrum.acceleration has {a.size} values for {f.size} frequencies")
        if not (np.isfinite(a).all() and (a >= 0).all() and (a > 0).any()):
            raise HarmonicError("Spectrum.acceleration must be finite, >= 0 and not all 0 m/s^2, "
                                f"got {a.tolist()!r}"[:200])
        object.__setattr__(self, "frequency", tuple(float(x) for x in f))
        object.__setattr__(self, "acceleration", tuple(float(x) for x in a))


def _flat(lo: float, hi: float, name: str) -> Spectrum:
    f = tuple(x for x in THIRD_OCTAVE_CENTRES if lo <= x <= hi)
    return Spectrum(f, (1.0,) * len(f), f"FLAT spectrum over the one-third-octave bands {lo:g}-{hi:g} Hz (the band "
                    f"range of ISO 10819's {name} test; equal band accelerations, NOT the standard's test spectrum)")


#: ISO 10819's "M" band range, 31.5-200 Hz, with FLAT (equal) band accelerations: not the standard's spectrum values.
FLAT_M = _flat(31.5, 200.0, "M")
#: ISO 10819's "H" band range, 200-1250 Hz, with FLAT (equal) band accelerations: not the standard's spectrum values.
FLAT_H = _flat(200.0, 1250.0, "H")


def glove_transmissibility(gloved: Model, spectrum: Spectrum | str = "M") -> float:
    """Spectrum-weighted transmissibility of a glove: Wh-weighted palm over Wh-weighted handle acceleration.

    ``TR_s = sqrt(sum_b (a_b |Wh_b| |TR_b|)^2) / sqrt(sum_b (a_b |Wh_b|)^2)`` with
    ``TR_b = H_palm / H_handle`` at the band centres (see the module docstring).

    Parameters
    ----------
    gloved : Model
        A model made by :func:`with_glove` (drive ``handle``).
    spectrum : Spectrum or {"M", "H"}
        The tool spectrum; ``"M"`` and ``"H"`` are :data:`FLAT_M` and :data:`FLAT_H`
        (flat spectra over ISO 10819's band ranges, not the standard's values).

    Returns
    -------
    float
        TR_s [1].

    Examples
    --------
    A stiff glove passes the motion unchanged, TR_s -> 1:

    >>> import harmonic
    >>> g = with_glove(harmonic.load("iso10068-z"), k=1e12, c=0.0)
    >>> round(glove_transmissibility(g, "M"), 6)
    1.0
    """
    from .quantities import transmissibility, unit_response
    from .sweep import model_arrays
    from .weighting import wh

    split = glove_of(gloved) if isinstance(gloved, Model) else None
    if split is None:
        raise HarmonicError("glove_transmissibility needs a model made by with_glove (drive point 'handle' joined "
                            f"to the palm by the element 'glove'), got {getattr(gloved, 'name', gloved)!r}")
    if isinstance(spectrum, str):
        spectra = {"M": FLAT_M, "H": FLAT_H}
        if spectrum not in spectra:
            raise HarmonicError(f"spectrum must be a Spectrum, 'M' or 'H', got {spectrum!r}")
        spectrum = spectra[spectrum]
    if not isinstance(spectrum, Spectrum):
        raise HarmonicError(f"spectrum must be a Spectrum, 'M' or 'H', got {spectrum!r}")
    f = np.asarray(spectrum.frequency)
    palm = gloved.point_ids.index(split[0].drive)
    m, C, K = model_arrays(gloved)
    H = unit_response(m, C, K, 2.0 * np.pi * f, gloved.drive_index)
    tr = np.abs(transmissibility(H, gloved.drive_index)[:, palm])
    weighted = np.asarray(spectrum.acceleration) * np.abs(wh(f))
    value = float(np.sqrt(np.sum((weighted * tr) ** 2)) / np.sqrt(np.sum(weighted**2)))
    if not math.isfinite(value):
        raise HarmonicError(f"glove_transmissibility of {gloved.name!r} is not finite (an undamped resonance on a "
                            "band centre)")
    return value
