"""validation: the independent time-domain cross-check of harmonic's closed forms.

:func:`simulate` integrates the equations of motion from rest with a scipy ODE
solver and takes the RMS powers from the time series (quadrature states);
:func:`crosscheck` runs the paper's 20 cases against ``harmonic.sweep`` (the
300 s window and the steady state) and writes ``reports/validation.md``.
Run it as ``harmonic validate`` or ``python -m validation``.

Only harmonic's model matrices enter the numeric answer; the closed forms are
used to compare, never to compute.

Examples
--------
>>> import validation
>>> validation.TIGHT.method, validation.PAPER.method
('DOP853', 'LSODA')
"""

from .simulate import PAPER, SETTINGS, TIGHT, Settings, simulate

__all__ = ["simulate", "Settings", "TIGHT", "PAPER", "SETTINGS"]
