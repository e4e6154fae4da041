"""The transmissibility of a glove (palm over handle) and its spectrum-weighted value (ISO 10819 practice).

For a model made by :func:`harmonic.with_glove` the force, or the prescribed
acceleration, acts on the handle h, and ``TR(f) = A_p / A_h = H_p / H_h`` (it does
not depend on the tool mass nor the glove's outer mass; see :mod:`harmonic.glove`).

Spectrum-weighted transmissibility (ISO 10819 practice). For a tool spectrum of
band accelerations ``a_b`` at band centres ``f_b`` and the ISO 5349-1 weighting
``Wh`` (:func:`harmonic.wh`),

    TR_s = sqrt(sum_b (a_b |Wh(f_b)| |TR(f_b)|)^2) / sqrt(sum_b (a_b |Wh(f_b)|)^2),

the Wh-weighted RMS palm acceleration over the Wh-weighted RMS handle acceleration
(bands are uncorrelated, so their mean squares add).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import HarmonicError
from .glove import glove_of
from .model import Model

__all__ = ["glove_transmissibility", "Spectrum", "FLAT_M", "FLAT_H", "THIRD_OCTAVE_CENTRES"]

#: Nominal one-third-octave band centres 25-1600 Hz [Hz] (ISO 266).
THIRD_OCTAVE_CENTRES = (25.0, 31.5, 40.0, 50.0, 63.0, 80.0, 100.0, 125.0, 160.0, 200.0, 250.0, 315.0, 400.0, 500.0,
                        630.0, 800.0, 1000.0, 1250.0, 1600.0)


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
    >>> g = harmonic.with_glove(harmonic.load("iso10068-z"), k=1e12, c=0.0)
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
