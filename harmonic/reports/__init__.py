"""The report generators: each writes one markdown report of ``reports/`` and its figures.

Each module is runnable, ``python -m harmonic.reports.NAME``:

- :mod:`harmonic.reports.paper`: the paper reproduction, ``reports/paper-reproduction.md``
  (also ``harmonic reproduce``);
- :mod:`harmonic.reports.biodynamics`: impedance, apparent mass and absorbed power,
  ``reports/biodynamics.md``;
- :mod:`harmonic.reports.impact`: the paper's comparison under impact-tool pulses and
  grinder noise, ``reports/impact-tools.md``;
- :mod:`harmonic.reports.study`: the design study (grids, Monte Carlo, sensitivity),
  ``reports/design-study.md``;
- :mod:`harmonic.reports.fitting`: fitting models to measurements and gloves (recovery,
  coverage, Dong's structure on ISO z, a glove, the benchmark), ``reports/fitting.md``.
- :mod:`harmonic.reports.exposure`: ISO 5349-1 exposure of two synthetic tool recordings and
  the power the ISO 10068 x/y/z models absorb under them, ``reports/exposure.md``.

Nothing is imported here: a report's module loads when it is used.
"""

__all__: list[str] = []
