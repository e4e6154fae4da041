"""Errors raised for bad user input.

Every error that a user can cause (a negative mass, a NaN, a zero frequency, an
unknown variant, a malformed model file) is a :class:`HarmonicError`, whose message
is one line naming the offending field and value. The command line turns these
into a one-line message on stderr and exit status 2.
"""

from __future__ import annotations

__all__ = ["HarmonicError", "ModelError", "HarmonicWarning"]


class HarmonicError(ValueError):
    """Bad input: the message names the field and the value, on one line."""


class ModelError(HarmonicError):
    """A model (file or object) that is malformed or physically invalid."""


class HarmonicWarning(UserWarning):
    """A result below the stated tolerance (e.g. a harmonic sum whose truncation estimate exceeds it): one line."""
