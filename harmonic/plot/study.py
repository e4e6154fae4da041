"""Figures of studies and Monte Carlo results over any quantity (input power, absorbed power, a_hw, impedance, ...).

- :func:`plot_study_quantity`: one variant, the quantity over frequency, one line per
  value of the study's first parameter axis (or over that axis for a one-frequency study);
- :func:`plot_quantity_quantiles`: a Monte Carlo result, the median and the 5-95 % band
  over the samples, per variant;
- :func:`figures_of_study`: every quantity of a study or Monte Carlo file as PNG figures
  (``harmonic plot``).

A complex quantity (impedance, apparent mass, transmissibility) is drawn as its modulus.

Examples
--------
>>> import harmonic
>>> ds = harmonic.study("iso10068-z", [10.0, 50.0, 200.0], vary={"tool_mass": [0.0, 6.0]}, quantity="a_hw")
>>> ax = plot_study_quantity(ds, "a_hw", variant="iso10068-z")
>>> len(ax.get_lines()), ax.get_ylabel()
(2, 'a_hw [m/s^2]')
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..errors import HarmonicError
from .common import axes as _axes

__all__ = ["QUANTITY_VARIABLES", "plot_study_quantity", "plot_quantity_quantiles", "figures_of_study",
           "quantity_variables"]

#: The variables a quantity study may hold, in the order their figures are drawn.
QUANTITY_VARIABLES = ("input_power", "absorbed_segment", "a_hw", "a_rms", "impedance", "apparent_mass",
                      "transmissibility")

#: Trailing dims of the variables (one panel or figure per label).
_CORE = ("segment", "point", "element")


def quantity_variables(ds: xr.Dataset) -> list[str]:
    """The quantity variables of ``ds`` that :func:`figures_of_study` draws.

    Examples
    --------
    >>> quantity_variables(xr.Dataset({"a_hw": 1.0, "total": 2.0}))
    ['a_hw']
    """
    return [v for v in QUANTITY_VARIABLES if v in ds.data_vars]


def _values(ds: xr.Dataset, name: str, where: dict) -> xr.DataArray:
    if name not in ds:
        raise HarmonicError(f"the Dataset has no variable {name!r} (quantities: {', '.join(quantity_variables(ds))})")
    da = ds[name].sel(where) if where else ds[name]
    return abs(da) if da.dtype.kind == "c" else da


def _label(ds: xr.Dataset, name: str) -> str:
    modulus = "|" if ds[name].dtype.kind == "c" else ""
    return f"{modulus}{name}{modulus} [{ds[name].attrs.get('units', '')}]"


def _parameter_dims(da: xr.DataArray) -> list[str]:
    return [d for d in da.dims if d not in ("variant", "frequency", "sample", "quantile", *_CORE)]


def plot_study_quantity(ds: xr.Dataset, name: str, *, variant: str, ax=None, **where):
    """A study's quantity for one variant: a line per value of the first parameter axis.

    ``where`` selects a label of a trailing dim (``segment="hand-tool"``, ``point=1``);
    further parameter axes are drawn at their first value. With one frequency the
    x axis is the first parameter axis. Returns the Axes.
    """
    ax = _axes(ax)
    da = _values(ds, name, where).sel(variant=variant)
    extra = [d for d in da.dims if d in _CORE]
    if extra:
        raise HarmonicError(f"plot_study_quantity: choose one {extra[0]} (e.g. {extra[0]}="
                            f"{ds[extra[0]].values[0]!r})")
    pdims = _parameter_dims(da)
    da = da.isel({d: 0 for d in pdims[1:]})
    f = ds.frequency.values
    if not pdims:
        ax.plot(f, da.values, color="C0", label=str(variant))
    elif f.size == 1:
        p = pdims[0]
        ax.plot(ds[p].values, da.isel(frequency=0).values, marker="o", label=f"{variant}, {f[0]:g} Hz")
        ax.set_xlabel(f"{p} [{ds[p].attrs.get('units', '')}]")
    else:
        p = pdims[0]
        colours = _colours(da.sizes[p])
        for i in range(da.sizes[p]):
            value = ds[p].values[i] if p in ds.coords else i
            ax.plot(f, da.isel({p: i}).values, color=colours[i], label=f"{p} = {value:g}"
                    if isinstance(value, (float, np.floating, int, np.integer)) else f"{p} = {value}")
    _finish(ax, ds, name, da.values, str(variant), where, frequency_axis=f.size > 1)
    if len(ax.get_lines()) <= 12:
        ax.legend(fontsize="small")
    return ax


def _finish(ax, ds, name: str, values, title: str, where: dict, *, frequency_axis: bool) -> None:
    """Log axes where they fit, the labels and the title (the variable's long name)."""
    if frequency_axis:
        if ds.sizes["frequency"] > 1:
            ax.set_xscale("log")
        ax.set_xlabel("Frequency [Hz]")
    if _positive(values):
        ax.set_yscale("log")
    ax.set_ylabel(_label(ds, name))
    ax.set_title(f"{title}{''.join(f', {k} {v}' for k, v in where.items())}: {ds[name].attrs.get('long_name', '')}",
                 fontsize="small")


def _positive(x) -> bool:
    x = np.asarray(x)
    return bool(np.isfinite(x).any() and np.nanmin(x) > 0)


def _colours(n: int):
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.9, max(n, 1))]


def plot_quantity_quantiles(ds: xr.Dataset, name: str, *, quantiles=(0.05, 0.5, 0.95), ax=None, **where):
    """A Monte Carlo result's quantity: median and band between two quantiles over the samples, per variant.

    Examples
    --------
    >>> import harmonic, numpy as np
    >>> mc = harmonic.montecarlo("iso10068-z", np.geomspace(5, 500, 10), samples=20, seed=1, quantity="a_hw")
    >>> len(plot_quantity_quantiles(mc, "a_hw").get_lines())
    1
    """
    if "sample" not in ds.dims:
        raise HarmonicError("plot_quantity_quantiles needs a Monte Carlo result (a sample dim)")
    ax = _axes(ax)
    da = _values(ds, name, where)
    lo, hi = float(quantiles[0]), float(quantiles[-1])
    q = da.quantile([lo, 0.5, hi], "sample")
    f = ds.frequency.values
    for i, v in enumerate(ds.variant.values):
        one = q.sel(variant=v).values
        ax.fill_between(f, one[0], one[2], color=f"C{i}", alpha=0.25, lw=0)
        ax.plot(f, one[1], color=f"C{i}", marker="o" if f.size == 1 else None,
                label=f"{v}: median, band {100 * lo:g}-{100 * hi:g} %")
    _finish(ax, ds, name, q.values, f"{ds.sizes['sample']} Monte Carlo samples", where, frequency_axis=True)
    ax.legend(fontsize="small")
    return ax


def figures_of_study(ds: xr.Dataset, out) -> list:
    """Every quantity of a study (panels per variant) or Monte Carlo result (quantiles) as PNG files in ``out``.

    One file per variable and label of its trailing dim (``absorbed_segment-hand-tool.png``,
    ``transmissibility-point1.png``); returns the paths.
    """
    from .common import write_figures

    names = quantity_variables(ds)
    if not names:
        raise HarmonicError("the Dataset has none of the study quantities "
                            f"({', '.join(QUANTITY_VARIABLES)})")
    mc = "sample" in ds.dims
    figures = []
    for name in names:
        core = [d for d in ds[name].dims if d in _CORE]
        labels = [{}] if not core else [{core[0]: x} for x in ds[core[0]].values]
        for where in labels:
            suffix = "".join(f"-{k}{x}" if k == "point" else f"-{x}" for k, x in where.items())
            if mc:
                draws = [lambda ax, n=name, w=where: plot_quantity_quantiles(ds, n, ax=ax, **w)]
            else:
                draws = [lambda ax, n=name, v=v, w=where: plot_study_quantity(ds, n, variant=v, ax=ax, **w)
                         for v in ds.variant.values]
            figures.append((f"{name}{suffix}{'-quantiles' if mc else ''}.png", draws))
    return write_figures(out, figures, panel=(6.5, 4.5) if not mc else (9, 5))
