"""Figures of sweeps and comparisons (matplotlib, imported only when a function is called).

Every function takes the data and an optional ``ax`` (a new figure is made when
it is None) and returns the :class:`matplotlib.axes.Axes` it drew on, with the
axes labelled in units. When no display is available the ``Agg`` backend is used.

- :func:`plot_spectrum`: RMS power of one kind vs frequency (log-log), per variant
  (summed over the points, the paper's eq. 4.2-4.7) or per point of one variant.
- :func:`plot_total`: the total RMS power vs frequency, per variant.
- :func:`plot_shares`: the share of each point (eq. 4.9) vs frequency, stacked.
- :func:`plot_increase`: ``IP - 100 %`` (eq. 4.1, the paper's Fig. 3) per kind.
- :func:`plot_ig`: ``IG - 100 %`` (eq. 4.8, Fig. 4) per variant.
- :func:`plot_segment_shares`: the segment shares at one frequency (Fig. 5).
- :func:`figures_of_sweep`: all the figures of a sweep as PNG files (``harmonic plot``).
- :func:`check_sweep`: raise a one-line HarmonicError unless a Dataset can be drawn that way.

Frequency axes are logarithmic. Dense sweeps (more than :data:`~harmonic.plot.common.DENSE` frequencies)
are drawn as curves, each point (or variant) with its own line style and a few
markers; a handful of frequencies as markers only, nothing interpolated between
them. The ISO 10068 validity range (10-500 Hz) is marked on ISO 10068 models only.
Power axes show :data:`DECADES` decades below the largest value drawn.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from ..errors import HarmonicError
from .common import DENSE, axes as _axes, is_iso, log_labels, mark_iso_range, pyplot

__all__ = ["plot_spectrum", "plot_total", "plot_total_quantiles", "plot_shares", "plot_increase", "plot_ig", "plot_segment_shares",
           "mark_frequencies", "figures_of_sweep", "check_sweep", "DECADES", "STYLES"]

_KIND_LABEL = {"inertia": "inertia", "loss": "loss", "elasticity": "elasticity", "total": "total"}


def _measure(ds: xr.Dataset) -> str:
    if ds.attrs.get("measure") == "window" and "window" in ds.attrs:
        return f"RMS over {float(ds.attrs['window']):g} s from rest"
    if ds.attrs.get("measure") == "steady":
        return "steady state"
    return ""


def _check_variant(ds: xr.Dataset, variant: str) -> None:
    if variant not in ds.variant.values:
        raise HarmonicError(f"variant {variant!r} is not in the data ({', '.join(map(str, ds.variant.values))})")


#: Line styles and markers per point (or variant) index: curves that overlap stay distinguishable.
STYLES = (("-", "o"), ("--", "s"), ("-.", "^"), (":", "D"), ((0, (5, 1, 1, 1)), "v"), ((0, (1, 1)), "P"))

#: A log power axis shows this many decades below the largest value drawn (smaller powers carry nothing).
DECADES = 8


#: The label of the minor frequency grid's collection (:func:`_minor_grid`; "_": never in a legend).
MINOR_GRID = "_minor grid"


def _minor_grid(ax, lo: float, hi: float) -> None:
    """Faint vertical grid lines at 2 and 5 of each decade in (lo, hi) [Hz], as one artist.

    The minor grid of a log axis without minor ticks: matplotlib builds a full
    tick (two marks, two labels and a grid line) for each, about a fifth of the
    time of drawing a sweep's figures.
    """
    decades = range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
    at = [m * 10.0 ** k for k in decades for m in (2.0, 5.0) if lo < m * 10.0 ** k < hi]
    if at:
        from matplotlib.collections import LineCollection

        lines = LineCollection([[(x, 0.0), (x, 1.0)] for x in at], transform=ax.get_xaxis_transform(),
                               colors="#b0b0b0", alpha=0.1, linewidths=0.8, zorder=1.5, label=MINOR_GRID)
        ax.add_collection(lines, autolim=False)          # the data limits stay the curves'



def _frequency_axis(ax, ds: xr.Dataset, *, style: str = "band", iso: bool = False) -> None:
    """Log frequency axis (also for a handful of frequencies, drawn as markers); the ISO range only if ``iso``."""
    ax.set_xlabel("Excitation frequency f [Hz]")
    f = ds.frequency.values
    ax.set_xscale("log")
    if f.size > DENSE:
        from matplotlib.ticker import NullLocator

        ax.set_xlim(f.min(), f.max())
        ax.xaxis.set_minor_locator(NullLocator())
        _minor_grid(ax, f.min(), f.max())      # 2 and 5 of each decade
        log_labels(ax.xaxis)                   # 10³ as plain text, not mathtext
    else:                                   # ticks at the frequencies drawn, in plain numbers
        from matplotlib.ticker import FixedLocator, NullLocator

        ax.set_xlim(f.min() / 1.35, f.max() * 1.35)
        ax.xaxis.set_major_locator(FixedLocator(f))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xticklabels([f"{x:g}" for x in f])
    if iso:
        mark_iso_range(ax, style=style)
    ax.grid(True, which="major", alpha=0.4)
    ax.grid(True, which="minor", alpha=0.1)


def _line(ax, ds: xr.Dataset, y, *, index: int = 0, **kw) -> None:
    """A curve over frequency: dense, a styled line with a few markers; a handful of frequencies, markers only."""
    ls, marker = STYLES[index % len(STYLES)]
    f = ds.frequency.values
    if f.size > DENSE:
        kw.setdefault("linestyle", ls)
        ax.plot(f, y, marker=marker, markevery=max(1, f.size // 8), markersize=4, **kw)
    else:
        kw.pop("linestyle", None)
        ax.plot(f, y, linestyle="none", marker=marker, markersize=7, **kw)


def _useful_range(ax, values) -> None:
    """Log power axis from the largest value down :data:`DECADES` decades (or the smallest value, if higher)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return
    top = float(v.max()) * 2.0
    bottom = max(float(v.min()) / 2.0, top / 10.0 ** DECADES)
    ax.set_ylim(bottom, top)
    if top / bottom > 1e3:             # minor ticks of many decades: a dense grid, and most of the drawing time
        from matplotlib.ticker import NullLocator

        ax.yaxis.set_minor_locator(NullLocator())


def mark_frequencies(ax, frequencies, *, label: str = "the paper's frequencies"):
    """Dotted vertical lines at ``frequencies`` [Hz], each labelled with its value, one legend entry.

    Examples
    --------
    >>> ax = pyplot().subplots()[1]
    >>> _ = ax.set_xscale("log"); _ = ax.set_xlim(1, 1000)
    >>> len(mark_frequencies(ax, [16, 30, 60, 90]).texts)
    4
    """
    for i, f in enumerate(frequencies):
        ax.axvline(f, color="0.35", lw=0.8, ls=":", zorder=1, label=label if i == 0 else None)
        ax.text(f, 0.99, f" {f:g} Hz", transform=ax.get_xaxis_transform(), rotation=90, va="top", ha="right",
                fontsize="x-small", color="0.3")
    return ax


def plot_spectrum(ds: xr.Dataset, kind: str, *, variant: str | None = None, ax=None):
    """RMS power of one kind vs frequency, log-log.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep (dims variant, frequency, point).
    kind : {"inertia", "loss", "elasticity", "total"}
        The kind of power; ``"total"`` is the three kinds together.
    variant : str, optional, keyword-only
        None: one curve per variant, the power summed over its points (eq. 4.2-4.7).
        A variant: one curve per point of that variant.
    ax : matplotlib Axes, optional, keyword-only

    Returns
    -------
    matplotlib.axes.Axes

    Examples
    --------
    >>> import harmonic, numpy as np
    >>> ds = harmonic.sweep("all", np.geomspace(1, 1000, 50))
    >>> ax = plot_spectrum(ds, "elasticity")
    >>> ax.get_xlabel(), ax.get_ylabel(), len(ax.get_lines())
    ('Excitation frequency f [Hz]', 'RMS power of elasticity [W]', 5)
    >>> len(plot_spectrum(ds, "loss", variant="dong2007-v1").get_lines())
    4
    """
    if kind not in _KIND_LABEL:
        raise HarmonicError(f"kind must be one of {', '.join(_KIND_LABEL)}, got {kind!r}")
    ax = _axes(ax)
    per_point = ds.inertia + ds.loss + ds.elasticity if kind == "total" else ds[kind]
    drawn = []
    if variant is None:
        for i, v in enumerate(ds.variant.values):
            y = per_point.sel(variant=v).sum("point", skipna=True).values
            _line(ax, ds, y, index=i, label=str(v), color=f"C{i}")
            drawn.append(y)
        ax.set_title(f"RMS power of {kind}, sum over the points ({_measure(ds)})")
    else:
        _check_variant(ds, variant)
        one = ds.sel(variant=variant)
        for i, p in enumerate(one.point.values):
            y = per_point.sel(variant=variant, point=p).values
            if np.all(np.isnan(y)):
                continue
            _line(ax, ds, y, index=i, label=f"z{p}: {one.point_name.sel(point=p).item()}", color=f"C{i}")
            drawn.append(y)
        ax.set_title(f"{variant}: RMS power of {kind} per point ({_measure(ds)})")
    ax.set_yscale("log")
    log_labels(ax.yaxis)
    _useful_range(ax, drawn)
    ax.set_ylabel(f"RMS power of {_KIND_LABEL[kind]} [W]")
    _frequency_axis(ax, ds, iso=is_iso(ds, variant))
    ax.legend(fontsize="small")
    return ax


def plot_total(ds: xr.Dataset, *, ax=None, linestyle: str = "-", label_suffix: str = ""):
    """Total RMS power (inertia + loss + elasticity, all points) vs frequency, one curve per variant.

    Examples
    --------
    >>> import harmonic, numpy as np
    >>> ax = plot_total(harmonic.sweep("all", np.geomspace(1, 1000, 50)))
    >>> ax.get_ylabel(), ax.get_yscale()
    ('Total RMS power [W]', 'log')
    """
    ax = _axes(ax)
    for i, v in enumerate(ds.variant.values):
        _line(ax, ds, ds.total.sel(variant=v).values, index=i, label=f"{v}{label_suffix}", linestyle=linestyle,
              color=f"C{i}")
    ax.set_yscale("log")
    log_labels(ax.yaxis)
    _useful_range(ax, ds.total.values)
    ax.set_ylabel("Total RMS power [W]")
    ax.set_title(f"Total RMS power in the hand-arm-tool system ({_measure(ds)})")
    _frequency_axis(ax, ds, iso=is_iso(ds))
    ax.legend(fontsize="small")
    return ax


def plot_shares(ds: xr.Dataset, variant: str, *, ax=None):
    """Share of each point in the total power (eq. 4.9) vs frequency, stacked to 100 %.

    Examples
    --------
    >>> import harmonic, numpy as np
    >>> ax = plot_shares(harmonic.sweep("all", np.geomspace(1, 1000, 50)), "iso10068-z")
    >>> ax.get_ylabel(), [float(y) for y in ax.get_ylim()]
    ('Share of the total power [%]', [0.0, 100.0])
    """
    _check_variant(ds, variant)
    ax = _axes(ax)
    one = ds.sel(variant=variant)
    rows, labels = [], []
    for p in one.point.values:
        y = one.share.sel(point=p).values
        if np.all(np.isnan(y)):
            continue
        rows.append(np.nan_to_num(y))
        labels.append(f"z{p}: {one.point_name.sel(point=p).item()}")
    if ds.frequency.size > DENSE:
        ax.stackplot(ds.frequency.values, np.array(rows), labels=labels, alpha=0.85)
    else:                          # a handful of frequencies: the values themselves, nothing interpolated
        for i, (y, text) in enumerate(zip(rows, labels)):
            _line(ax, ds, y, index=i, label=text, color=f"C{i}")
    ax.set_ylim(0.0, 100.0)
    ax.set_ylabel("Share of the total power [%]")
    ax.set_title(f"{variant}: share of each point, eq. 4.9 ({_measure(ds)})")
    _frequency_axis(ax, ds, style="lines", iso=is_iso(ds, variant))
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return ax


def _bars(ax, groups, series: dict, *, xlabel: str, ylabel: str, marks: dict | None = None,
          mark_label: str = "paper"):
    """Grouped bars: ``series[name]`` has one value per group; ``marks[name]`` the same, drawn as markers."""
    x = np.arange(len(groups))
    width = 0.8 / max(len(series), 1)
    marked = False
    for i, (name, values) in enumerate(series.items()):
        pos = x - 0.4 + width * (i + 0.5)
        ax.bar(pos, values, width, label=name, color=f"C{i}")
        if marks and name in marks:
            m = np.asarray(marks[name], dtype=float)
            ax.plot(pos, m, linestyle="none", marker="D", markersize=6, markerfacecolor="white",
                    markeredgecolor="black", label=mark_label if not marked else None)
            marked = True
    ax.set_xticks(x, [str(g) for g in groups])
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def _freq_labels(c: xr.Dataset):
    return [f"{f:g} Hz" for f in c.frequency.values]


def plot_increase(c: xr.Dataset, variant: str, *, ax=None):
    """``IP - 100 %`` per kind of power vs frequency for one variant (eq. 4.1, the paper's Fig. 3).

    Parameters
    ----------
    c : xarray.Dataset
        A result of :func:`harmonic.compare`.
    variant : str
        The compared variant.

    Examples
    --------
    >>> import harmonic
    >>> c = harmonic.compare(harmonic.sweep("all", [16, 30, 60, 90], window=300.0))
    >>> ax = plot_increase(c, "dong2007-v2")
    >>> ax.get_ylabel()
    'Increase over iso10068-z, IP - 100 [%]'
    """
    _check_variant(c, variant)
    ax = _axes(ax)
    ref = c.attrs.get("reference", "reference")
    series = {str(k): (c.ip.sel(kind=k, variant=variant).values - 100.0) for k in c.kind.values}
    _bars(ax, _freq_labels(c), series, xlabel="Excitation frequency", ylabel=f"Increase over {ref}, IP - 100 [%]")
    ax.axhline(0.0, color="black", lw=0.8)
    ax.set_title(f"{variant}: power per kind relative to {ref} ({_measure(c)})")
    return ax


def plot_ig(c: xr.Dataset, *, ax=None, paper: dict | None = None):
    """``IG - 100 %`` of the total power per variant and frequency (eq. 4.8, the paper's Fig. 4).

    Parameters
    ----------
    c : xarray.Dataset
        A result of :func:`harmonic.compare`.
    paper : dict, optional, keyword-only
        ``{variant: [value per frequency]}`` printed by the paper (Table 5, ``|IG - 100|``),
        drawn as markers over the bars.

    Examples
    --------
    >>> import harmonic
    >>> c = harmonic.compare(harmonic.sweep("all", [16, 30, 60, 90], window=300.0))
    >>> ax = plot_ig(c, paper={"dong2007-v2": [2, 47, 14, 2]})
    >>> ax.get_ylabel(), len(ax.patches)
    ('Total power increase over iso10068-z, IG - 100 [%]', 16)
    """
    ax = _axes(ax)
    ref = c.attrs.get("reference", "reference")
    variants = [str(v) for v in c.variant.values if str(v) != ref]
    groups = _freq_labels(c)
    series = {v: c.ig.sel(variant=v).values - 100.0 for v in variants}
    _bars(ax, groups, series, xlabel="Excitation frequency",
          ylabel=f"Total power increase over {ref}, IG - 100 [%]", marks=paper,
          mark_label="paper, Table 5 (|IG - 100|)")
    ax.axhline(0.0, color="black", lw=0.8)
    ax.set_title(f"Total power relative to {ref} ({_measure(c)})")
    return ax


def plot_segment_shares(c: xr.Dataset, frequency: float, *, ax=None, paper: dict | None = None):
    """Share of the total power on each body segment at one frequency, per variant (eq. 4.9, Fig. 5).

    Dong's z3 and z4 are summed into the hand-tool segment (the paper's theoretical point).

    Parameters
    ----------
    c : xarray.Dataset
        A result of :func:`harmonic.compare`.
    frequency : float
        One of ``c.frequency`` [Hz].
    paper : dict, optional, keyword-only
        ``{segment: {variant: value}}`` printed by the paper, drawn as markers.

    Examples
    --------
    >>> import harmonic
    >>> c = harmonic.compare(harmonic.sweep("all", [16, 30, 60, 90], window=300.0))
    >>> ax = plot_segment_shares(c, 16.0, paper={"shoulder-arm": {"iso10068-z": 40}})
    >>> ax.get_ylabel(), len(ax.patches)
    ('Share of the total power [%]', 15)
    """
    if float(frequency) not in c.frequency.values:
        raise HarmonicError(f"frequency {frequency!r} Hz is not in the comparison "
                            f"({', '.join(f'{f:g}' for f in c.frequency.values)})")
    ax = _axes(ax)
    at = c.segment_share.sel(frequency=float(frequency))
    variants = [str(v) for v in c.variant.values]
    series = {str(s): at.sel(segment=s).values for s in c.segment.values}
    marks = None
    if paper:
        marks = {s: [paper.get(s, {}).get(v, np.nan) for v in variants] for s in series}
    _bars(ax, variants, series, xlabel="Model variant", ylabel="Share of the total power [%]", marks=marks,
          mark_label="paper (text of section 4)")
    ax.set_ylim(0, 125)
    ax.set_yticks(range(0, 101, 20))
    ax.legend(fontsize="small", loc="upper center", ncol=2)
    ax.set_title(f"Share of the total power per body segment at {float(frequency):g} Hz ({_measure(c)})")
    return ax


def plot_total_quantiles(ds: xr.Dataset, *, quantiles=(0.05, 0.5, 0.95), ax=None):
    """Monte Carlo distribution of the total RMS power vs frequency: the median and a band between two quantiles.

    ``ds`` is a :func:`harmonic.montecarlo` result (a ``sample`` dim); one colour per
    variant, the band from ``quantiles[0]`` to ``quantiles[-1]`` over the samples.

    Examples
    --------
    >>> import harmonic, numpy as np
    >>> ax = plot_total_quantiles(harmonic.montecarlo("iso10068-z", np.geomspace(5, 500, 20), samples=20, seed=1))
    >>> ax.get_ylabel(), len(ax.get_lines())
    ('Total RMS power [W]', 1)
    """
    if "sample" not in ds.dims:
        raise HarmonicError("plot_total_quantiles needs a Monte Carlo result (a sample dim), e.g. harmonic.montecarlo")
    ax = _axes(ax)
    lo, mid, hi = (float(q) for q in (quantiles[0], 0.5, quantiles[-1]))
    q = ds.total.quantile([lo, mid, hi], "sample")
    f = ds.frequency.values
    for i, v in enumerate(ds.variant.values):
        one = q.sel(variant=v).values
        ax.fill_between(f, one[0], one[2], color=f"C{i}", alpha=0.25, lw=0)
        ax.plot(f, one[1], color=f"C{i}", label=f"{v}: median, band {100 * lo:g}-{100 * hi:g} %")
    ax.set_yscale("log")
    log_labels(ax.yaxis)
    _useful_range(ax, q.values)
    ax.set_ylabel("Total RMS power [W]")
    ax.set_title(f"Total RMS power over {ds.sizes['sample']} Monte Carlo samples ({_measure(ds)})")
    _frequency_axis(ax, ds, iso=is_iso(ds))
    ax.legend(fontsize="small")
    return ax


def _grid(ds: xr.Dataset, draw, path, *, title: str, legend_outside: bool = False):
    """One subplot per variant, ``draw(ds, variant, ax)`` on each; saved to ``path``.

    The margins are fixed (no tight layout: it draws every figure once more, half the time of ``harmonic plot``).
    """
    plt = pyplot()
    variants = [str(v) for v in ds.variant.values]
    cols = 1 if len(variants) == 1 else 2
    rows = -(-len(variants) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(8 * cols, 4.2 * rows), squeeze=False)
    try:
        for ax, v in zip(axes.ravel(), variants):
            draw(ds, v, ax)
        for ax in axes.ravel()[len(variants):]:
            ax.set_visible(False)
        fig.suptitle(title)
        height = 4.2 * rows                                     # [in]: margins of 0.7 in above, 0.55 in below
        fig.subplots_adjust(left=0.07 if cols == 2 else 0.12, right=0.85 if legend_outside else 0.98,
                            bottom=0.55 / height, top=1 - 0.7 / height, wspace=0.75 if legend_outside else 0.22,
                            hspace=0.5)
        fig.savefig(path, dpi=110, format="png", pil_kwargs={"compress_level": 1})
    finally:
        plt.close(fig)
    return path


#: Dims of a sweep (:func:`harmonic.sweep`), the only ones :func:`figures_of_sweep` draws.
_SWEEP_DIMS = ("variant", "frequency", "point")


def check_sweep(ds: xr.Dataset, *, name: str = "the Dataset") -> None:
    """Raise a one-line :class:`HarmonicError` unless ``ds`` is a sweep :func:`figures_of_sweep` can draw.

    A sweep has the variables inertia, loss, elasticity, total and share, real
    numbers with their units (W, %), the dims (variant, frequency, point) and
    nothing else (a study's parameter or sample dims must be selected away first),
    see :func:`harmonic.sweep.check_sweep`, and some total power > 0 (log axes).
    ``name`` starts the message (e.g. ``"file 'x.nc'"``).

    Examples
    --------
    >>> import harmonic
    >>> check_sweep(harmonic.study("iso10068-z", [16.0], vary={"tool_mass": [2.0, 6.0]}))
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: the Dataset has extra dims (tool_mass): plot a sweep file, or select one value first
    """
    from ..sweep import check_sweep as check_contents

    if not isinstance(ds, xr.Dataset):
        raise HarmonicError(f"{name} is not a harmonic sweep (an xarray.Dataset), got {type(ds).__name__}")
    extra = [str(d) for d in ds.dims if d not in _SWEEP_DIMS]
    if extra and all(v in ds for v in ("inertia", "total")):
        raise HarmonicError(f"{name} has extra dims ({', '.join(extra)}): plot a sweep file, or select one value "
                            "first")
    check_contents(ds, name=name)
    total = np.asarray(ds.total.values, dtype=float)
    if not (np.isfinite(total) & (total > 0)).any():
        raise HarmonicError(f"{name}: the total power is zero or NaN everywhere, nothing to draw on log axes "
                            f"(measure: {_measure(ds)})")


def figures_of_sweep(ds: xr.Dataset, out, *, progress=None) -> list:
    """Write the figures of a sweep to the directory ``out``; return their paths.

    ``total.png`` (total power per variant), ``inertia.png``, ``loss.png``,
    ``elasticity.png`` (the power of that kind at each point, one panel per
    variant) and ``shares.png`` (the share of each point vs frequency, one panel
    per variant). ``progress``, if given, is called with no argument after each figure.

    The Dataset is checked first with :func:`check_sweep` (nothing is written if it
    fails); the figures are published by rename only when all five are complete
    (:class:`harmonic.plot.common.Staged`): a failure or a signal midway leaves
    the previous figures as they were.

    Examples
    --------
    >>> import harmonic, numpy as np, tempfile
    >>> paths = figures_of_sweep(harmonic.sweep("iso10068-z", np.geomspace(1, 1000, 30)), tempfile.mkdtemp())
    >>> [p.name for p in paths]
    ['total.png', 'inertia.png', 'loss.png', 'elasticity.png', 'shares.png']
    """
    from pathlib import Path

    from .common import Staged

    check_sweep(ds)
    plt = pyplot()
    tick = progress or (lambda: None)
    with Staged(Path(out)) as stage:           # the previous figures stay until all new ones are complete
        fig, ax = plt.subplots(figsize=(8, 5))
        try:
            plot_total(ds, ax=ax)
            fig.subplots_adjust(left=0.1, right=0.97, bottom=0.11, top=0.93)    # fixed: no layout pass (tight_layout)
            fig.savefig(stage("total.png"), dpi=110, format="png", pil_kwargs={"compress_level": 1})
        finally:
            plt.close(fig)
        tick()
        for kind in ("inertia", "loss", "elasticity"):
            _grid(ds, lambda d, v, a, kind=kind: plot_spectrum(d, kind, variant=v, ax=a),
                  stage(f"{kind}.png"), title=f"RMS power of {kind} at each point ({_measure(ds)})")
            tick()
        _grid(ds, lambda d, v, a: plot_shares(d, v, ax=a), stage("shares.png"), legend_outside=True,
              title=f"Share of each point in the total power, eq. 4.9 ({_measure(ds)})")
        tick()
    return stage.paths
