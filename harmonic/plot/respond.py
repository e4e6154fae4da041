"""Figures of :func:`harmonic.respond` results (matplotlib imported only when a function is called).

- :func:`plot_absorbed`: the power absorbed in each body segment per variant and
  excitation, with the input power (the body's power, drawn first);
- :func:`plot_distribution`: the paper's measure, total RMS power per variant and
  excitation, each bar split by body segment (eq. 4.9, points of one segment summed);
- :func:`plot_excitation_spectrum`: the harmonic amplitudes ``|F_k|`` (or band
  RMS values) of each excitation;
- :func:`plot_input_spectrum`: the time-mean input power of each harmonic or
  band, per variant, for one excitation;
- :func:`figures_of_respond`: the three as PNG files (``harmonic plot`` on a
  respond file); :func:`check_respond` refuses other Datasets in one line.
"""

from __future__ import annotations


import numpy as np
import xarray as xr

from ..errors import HarmonicError
from ..model import SEGMENTS
from .common import axes as _axes, write_figures

__all__ = ["plot_absorbed", "plot_distribution", "plot_excitation_spectrum", "plot_input_spectrum", "figures_of_respond",
           "check_respond", "is_respond"]


def is_respond(ds) -> bool:
    """True for a Dataset made by :func:`harmonic.respond`."""
    return isinstance(ds, xr.Dataset) and ds.attrs.get("kind") == "respond"


def check_respond(ds, *, name: str = "the Dataset") -> None:
    """Raise a one-line :class:`HarmonicError` unless ``ds`` is a respond result with some power > 0.

    Examples
    --------
    >>> import harmonic
    >>> check_respond(harmonic.sweep("iso10068-z", [16.0]))
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: the Dataset is not a harmonic respond result (attribute kind = 'respond' missing)
    """
    if not is_respond(ds):
        raise HarmonicError(f"{name} is not a harmonic respond result (attribute kind = 'respond' missing)")
    total = np.asarray(ds.total.values, dtype=float)
    if not (np.isfinite(total) & (total > 0)).any():
        raise HarmonicError(f"{name}: the total power is zero or NaN everywhere, nothing to draw")


def _segment_totals(ds: xr.Dataset) -> xr.DataArray:
    """Total RMS power on each body segment (variant, excitation, segment) [W]."""
    per_point = (ds.inertia + ds.loss + ds.elasticity).isel(frequency=0)
    return xr.concat([per_point.where(ds.point_segment == s).sum("point", skipna=True) for s in SEGMENTS],
                     dim="segment_of_point")


def _stacked(ax, ds, seg, *, ylabel: str, title: str, marks=None):
    """Stacked bars of ``seg`` (segment, variant, excitation) [W]: groups per variant, a bar per excitation."""
    V, X = ds.sizes["variant"], ds.sizes["excitation"]
    width = 0.8 / X
    colors = ["#4c72b0", "#dd8452", "#55a868"]
    hatches = ["", "//", "..", "xx", "\\\\", "++"]
    for j in range(X):
        x = np.arange(V) + (j - (X - 1) / 2) * width
        bottom = np.zeros(V)
        for s, name in enumerate(SEGMENTS):
            h = np.nan_to_num(seg[s, :, j])
            ax.bar(x, h, width, bottom=bottom, color=colors[s % 3], hatch=hatches[j % len(hatches)],
                   edgecolor="black", linewidth=0.4, label=name if j == 0 else None)
            bottom += h
        if marks is not None:
            ax.plot(x, marks[:, j], "k_", ms=14, mew=2, label="input power" if j == 0 else None)
    ax.set_xticks(np.arange(V))
    ax.set_xticklabels([str(v) for v in ds.variant.values], rotation=20)
    ax.set_ylabel(ylabel)
    ax.set_xlabel("Variant (bars: " + "; ".join(f"{hatches[j % 6] or 'plain'} = {ds.excitation.values[j]}"
                                             for j in range(X)) + ")", fontsize="small")
    ax.legend(fontsize="small", title="body segment")
    ax.set_title(title)
    return ax


def plot_absorbed(ds: xr.Dataset, *, ax=None):
    """Stacked bars: the time-mean power absorbed in each body segment per variant and excitation, input marked.

    The body's power: the segments add up to the input power ``<F z'_d>`` (a black
    tick on each bar; equal in steady state, First Principle).

    Examples
    --------
    >>> from harmonic.excitation import PulseTrain, Sine
    >>> from harmonic.respond import respond
    >>> ax = plot_absorbed(respond("all", [PulseTrain(500.0, 30.0, 4e-3), Sine(30.0, 200.0)]))
    >>> ax.get_ylabel()
    'Absorbed power, time mean [W]'
    """
    ax = _axes(ax)
    seg = ds.absorbed_segment.isel(frequency=0).transpose("segment", "variant", "excitation").values
    marks = ds.input_power.isel(frequency=0).transpose("variant", "excitation").values
    return _stacked(ax, ds, seg, marks=marks, ylabel="Absorbed power, time mean [W]",
                    title="Power absorbed by the body, per segment (bars), and input power (ticks)")


def plot_distribution(ds: xr.Dataset, *, ax=None):
    """The paper's measure: stacked bars of the total RMS power per variant and excitation, split by body segment.

    The RMS powers of inertia, loss and elasticity (eq. 4.2-4.9) are the paper's
    bookkeeping of the energy equation's terms, not power the body absorbs
    (:func:`plot_absorbed`).

    Examples
    --------
    >>> import harmonic
    >>> from harmonic.excitation import PulseTrain, Sine
    >>> from harmonic.respond import respond
    >>> ax = plot_distribution(respond("all", [PulseTrain(500.0, 30.0, 4e-3), Sine(30.0, 200.0)]))
    >>> ax.get_ylabel()
    'Total RMS power [W]'
    """
    ax = _axes(ax)
    return _stacked(ax, ds, _segment_totals(ds).values, ylabel="Total RMS power [W]",
                    title="The paper's measure: total RMS power of inertia, loss and elasticity per body segment")


def plot_excitation_spectrum(ds: xr.Dataset, *, ax=None):
    """Harmonic amplitudes |F_k| (periodic) or band RMS values (random) of each excitation vs frequency.

    Examples
    --------
    >>> from harmonic.excitation import PulseTrain
    >>> from harmonic.respond import respond
    >>> ax = plot_excitation_spectrum(respond("iso10068-z", PulseTrain(500.0, 30.0, 4e-3)))
    >>> ax.get_xlabel()
    'Frequency [Hz]'
    """
    ax = _axes(ax)
    unit = ds.excitation_amplitude.attrs.get("units", "")
    for j, label in enumerate(ds.excitation.values):
        f = ds.line_frequency.values[j]
        a = ds.excitation_amplitude.values[j]
        ok = np.isfinite(f) & np.isfinite(a) & (a > 0)
        ax.plot(f[ok], a[ok], "o-" if ok.sum() < 40 else "-", ms=3, label=str(label))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("Frequency [Hz]")
    ax.set_ylabel(f"Harmonic amplitude or band RMS [{unit}]")
    ax.legend(fontsize="small")
    ax.set_title("Spectrum of the excitation")
    return ax


def plot_input_spectrum(ds: xr.Dataset, *, excitation: int = 0, ax=None):
    """Time-mean input power of each harmonic or band, per variant, for excitation number ``excitation``.

    Examples
    --------
    >>> from harmonic.excitation import PulseTrain
    >>> from harmonic.respond import respond
    >>> ax = plot_input_spectrum(respond("all", PulseTrain(500.0, 30.0, 4e-3)))
    >>> ax.get_ylabel()
    'Input power per harmonic or band [W]'
    """
    ax = _axes(ax)
    if not 0 <= excitation < ds.sizes["excitation"]:
        raise HarmonicError(f"excitation must be from 0 to {ds.sizes['excitation'] - 1}, got {excitation!r}")
    f = ds.line_frequency.values[excitation]
    lines = ds.line_input_power.values[:, excitation]
    if not (np.isfinite(lines) & (lines > 0)).any():
        raise HarmonicError("no input power per harmonic or band to draw (a window from rest has none: its "
                            "harmonics exchange energy with the transient)")
    for i, v in enumerate(ds.variant.values):
        p = ds.line_input_power.values[i, excitation]
        ok = np.isfinite(f) & np.isfinite(p) & (p > 0)
        ax.plot(f[ok], p[ok], "o-" if ok.sum() < 40 else "-", ms=3, label=str(v))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("Frequency [Hz]")
    ax.set_ylabel("Input power per harmonic or band [W]")
    ax.legend(fontsize="small")
    ax.set_title(f"Input power spectrum: {ds.excitation.values[excitation]}")
    return ax


def figures_of_respond(ds: xr.Dataset, out) -> list:
    """Write ``power.png`` (the body's absorbed and input power, first), ``distribution.png`` (the paper's measure), ``excitation-spectrum.png`` and ``input-spectrum.png`` (one per excitation
    beyond the first: ``input-spectrum-2.png`` ...; none for a window from rest) to ``out``; return their paths.

    Nothing is left behind if drawing fails midway.

    Examples
    --------
    >>> import tempfile
    >>> from harmonic.excitation import PulseTrain
    >>> from harmonic.respond import respond
    >>> [p.name for p in figures_of_respond(respond("iso10068-z", PulseTrain(500.0, 30.0, 4e-3)), tempfile.mkdtemp())]
    ['power.png', 'distribution.png', 'excitation-spectrum.png', 'input-spectrum.png']
    """
    check_respond(ds)
    if "axis" in ds.dims:                    # a tri-axial recording: one model per axis, the powers by segment and axis
        from .exposure import plot_absorbed_axes

        return write_figures(out, [("absorbed.png", [lambda ax: plot_absorbed_axes(ds, ax=ax)])], panel=(9, 5))
    jobs = [("power.png", lambda ax: plot_absorbed(ds, ax=ax)),
            ("distribution.png", lambda ax: plot_distribution(ds, ax=ax)),
            ("excitation-spectrum.png", lambda ax: plot_excitation_spectrum(ds, ax=ax))]
    for j in range(ds.sizes["excitation"]):
        p = ds.line_input_power.values[:, j]
        if not (np.isfinite(p) & (p > 0)).any():      # a window from rest has no per-harmonic input power
            continue
        jobs.append((f"input-spectrum{'' if j == 0 else f'-{j + 1}'}.png",
                     lambda ax, j=j: plot_input_spectrum(ds, excitation=j, ax=ax)))
    return write_figures(out, [(name, [draw]) for name, draw in jobs], panel=(9, 5))
