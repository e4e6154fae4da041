"""The sections of the performance benchmark (``harmonic bench``, :mod:`validation.benchmark`).

One module per section, each measuring one thing as ratios to a baseline timed in
the same run: :mod:`~validation.bench.steady` (sweeps), :mod:`~validation.bench.start`
(start-up), :mod:`~validation.bench.window_items` and :mod:`~validation.bench.window`
(the window measure), :mod:`~validation.bench.study` (design studies),
:mod:`~validation.bench.excitations` (``harmonic.respond``), :mod:`~validation.bench.csv`
(the tidy CSV), :mod:`~validation.bench.accuracy` and :mod:`~validation.bench.memory`;
each has ``run(*, quick)``, ``render(result)``, ``SIZES``, ``TINY`` and ``TITLE``.
:mod:`~validation.bench.tools` holds what they share (round-robin timing, medians,
the systems). Two studies are run by hand: ``python -m validation.bench.cost`` (the
cost model's constants) and ``python -m validation.bench.cluster`` (when a dask
cluster pays).
"""

__all__: list[str] = []
