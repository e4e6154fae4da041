"""Figures of every result harmonic computes (matplotlib, imported only when a function draws).

Every plot function takes the data and an optional ``ax`` (a new figure is made
when it is None) and returns the :class:`matplotlib.axes.Axes` it drew on, with
the axes labelled in units. When no display is available the ``Agg`` backend is
used. One module per kind of result, all their functions here as well:

- :mod:`harmonic.plot.sweep`: sweeps and the paper's comparison
  (:func:`plot_spectrum`, :func:`plot_total`, :func:`plot_shares`,
  :func:`plot_increase`, :func:`plot_ig`, :func:`plot_segment_shares`,
  :func:`figures_of_sweep`);
- :mod:`harmonic.plot.responses`: biodynamic responses (:func:`plot_impedance`,
  :func:`plot_apparent_mass`, :func:`plot_absorbed_segment`, :func:`figures_of_responses`);
- :mod:`harmonic.plot.respond`: the response to an excitation (:func:`plot_distribution`,
  :func:`plot_excitation_spectrum`, :func:`plot_input_spectrum`, :func:`figures_of_respond`);
- :mod:`harmonic.plot.study`: studies and Monte Carlo results over any quantity
  (:func:`plot_study_quantity`, :func:`plot_quantity_quantiles`, :func:`figures_of_study`);
- :mod:`harmonic.plot.fit`: a fit's data against the fitted model (:func:`plot_fit`, :func:`save_fit_figure`);
- :mod:`harmonic.plot.exposure`: an exposure assessment and the body under a recording
  (:func:`plot_band_spectra`, :func:`plot_running`, :func:`plot_absorbed_axes`, :func:`figures_of_exposure`);
- :mod:`harmonic.plot.common`: :func:`pyplot` (Agg without a display), new axes,
  :func:`write_figures` (all the files of a figure set, or none), :func:`mark_iso_range`.

Examples
--------
>>> import harmonic.plot
>>> harmonic.plot.ISO_RANGE, callable(harmonic.plot.figures_of_responses)
((10.0, 500.0), True)
"""

from __future__ import annotations

from .exposure import figures_of_exposure, plot_absorbed_axes, plot_band_spectra, plot_running
from .common import DENSE, ISO_RANGE, is_iso, mark_iso_range, pyplot, write_figures
from .fit import plot_fit, save_fit_figure
from .respond import (check_respond, figures_of_respond, is_respond, plot_absorbed, plot_distribution,
                      plot_excitation_spectrum, plot_input_spectrum)
from .responses import (PARTS, check_responses, figures_of_responses, is_responses, plot_absorbed_segment,
                        plot_apparent_mass, plot_impedance, plot_input_power, plot_transmissibility)
from .study import figures_of_study, plot_quantity_quantiles, plot_study_quantity
from .sweep import (DECADES, STYLES, check_sweep, figures_of_sweep, mark_frequencies, plot_increase, plot_ig,
                    plot_segment_shares, plot_shares, plot_spectrum, plot_total, plot_total_quantiles)

__all__ = [
    # sweeps and comparisons
    "plot_spectrum", "plot_total", "plot_shares", "plot_increase", "plot_ig", "plot_segment_shares",
    "mark_frequencies", "figures_of_sweep", "check_sweep", "DECADES", "STYLES", "plot_total_quantiles",
    # biodynamic responses
    "plot_impedance", "plot_apparent_mass", "plot_absorbed_segment", "figures_of_responses", "is_responses",
    "check_responses", "PARTS", "plot_input_power", "plot_transmissibility",
    # studies and Monte Carlo results over any quantity
    "plot_study_quantity", "plot_quantity_quantiles", "figures_of_study",
    # the response to an excitation
    "plot_absorbed", "plot_distribution", "plot_excitation_spectrum", "plot_input_spectrum", "figures_of_respond", "check_respond",
    "is_respond",
    # a fit
    "plot_fit", "save_fit_figure",
    # an exposure assessment
    "plot_band_spectra", "plot_running", "plot_absorbed_axes", "figures_of_exposure",
    # shared
    "pyplot", "write_figures", "mark_iso_range", "is_iso", "ISO_RANGE", "DENSE",
]
