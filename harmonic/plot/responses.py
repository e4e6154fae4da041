"""Figures of biodynamic response files (:func:`harmonic.responses`, ``harmonic responses``).

Every function takes the Dataset and an optional ``ax`` and returns the Axes,
labelled in units; matplotlib is imported inside (Agg without a display, as
:func:`harmonic.plot.pyplot`). When an ISO 10068 model is among the variants, the
frequencies outside its 10-500 Hz range are shaded (:func:`harmonic.plot.mark_iso_range`).

- :func:`plot_impedance`: driving-point impedance, modulus [N s/m] or phase [deg];
- :func:`plot_apparent_mass`: apparent mass, modulus [kg] or phase [deg];
- :func:`plot_absorbed_segment`: absorbed power of one body segment [W], per variant;
- :func:`figures_of_responses`: all of them as PNG files (``harmonic plot FILE.nc``);
- :func:`is_responses`, :func:`check_responses`: recognise and check a response Dataset.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from ..errors import HarmonicError
from ..model import SEGMENTS

__all__ = ["plot_impedance", "plot_apparent_mass", "plot_absorbed_segment", "plot_input_power",
           "plot_transmissibility", "figures_of_responses",
           "is_responses", "check_responses", "PARTS"]

#: The parts of a complex response that can be drawn.
PARTS = ("modulus", "phase")

_NEEDED = ("impedance", "apparent_mass", "absorbed_segment", "input_power", "transmissibility")


def is_responses(ds) -> bool:
    """True for a Dataset of :func:`harmonic.responses` (the attr ``kind = "responses"``).

    Examples
    --------
    >>> import harmonic
    >>> from harmonic.responses import responses
    >>> is_responses(responses("iso10068-z", [16.0])), is_responses(harmonic.sweep("iso10068-z", [16.0]))
    (True, False)
    """
    return isinstance(ds, xr.Dataset) and ds.attrs.get("kind") == "responses"


def check_responses(ds, *, name: str = "the Dataset") -> None:
    """Raise a one-line :class:`HarmonicError` unless ``ds`` is a response Dataset that can be drawn.

    Examples
    --------
    >>> from harmonic.responses import responses
    >>> check_responses(responses("iso10068-z", [16.0]).drop_vars("impedance"))
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: the Dataset is not a harmonic responses file (variable 'impedance' missing)
    """
    if not isinstance(ds, xr.Dataset):
        raise HarmonicError(f"{name} is not a harmonic responses file (an xarray.Dataset), got {type(ds).__name__}")
    for v in _NEEDED:
        if v not in ds:
            raise HarmonicError(f"{name} is not a harmonic responses file (variable {v!r} missing)")
    extra = [str(d) for d in ds.impedance.dims if d not in ("variant", "frequency")]
    if extra:
        raise HarmonicError(f"{name} has extra dims ({', '.join(extra)}): select one value first")


def _axis(ax, ds: xr.Dataset) -> None:
    from .common import mark_iso_range

    f = ds.frequency.values
    ax.set_xlabel("Excitation frequency f [Hz]")
    ax.set_xscale("log")
    if f.size > 1:
        ax.set_xlim(f.min(), f.max())
    if any(str(v).startswith("iso10068") for v in ds.variant.values):
        mark_iso_range(ax)
    ax.grid(True, which="major", alpha=0.4)
    ax.grid(True, which="minor", alpha=0.1)


def _lines(ax, ds: xr.Dataset, values: xr.DataArray) -> None:
    from .common import DENSE

    marker = None if ds.frequency.size > DENSE else "o"
    for i, v in enumerate(ds.variant.values):
        ax.plot(ds.frequency.values, values.sel(variant=v).values, marker=marker, color=f"C{i}", label=str(v))


def _excitation(ds: xr.Dataset) -> str:
    if ds.attrs.get("excitation") == "acceleration":
        return f"prescribed acceleration {float(ds.attrs['acceleration']):.4g} m/s^2 peak"
    return f"F0 = {float(ds.attrs.get('force_amplitude', float('nan'))):g} N peak"


def _complex(ax, ds, name: str, part: str, label: str, units: str):
    if part not in PARTS:
        raise HarmonicError(f"part must be one of {', '.join(PARTS)}, got {part!r}")
    from .common import axes as _axes

    ax = _axes(ax)
    z = ds[name]
    if part == "modulus":
        _lines(ax, ds, abs(z))
        ax.set_yscale("log")
        ax.set_ylabel(f"|{label}| [{units}]")
    else:
        _lines(ax, ds, xr.apply_ufunc(lambda x: np.degrees(np.angle(x)), z))
        ax.set_ylabel(f"Phase of the {label.lower()} [deg]")
    ax.set_title(f"{label}, {part} (tool mass {float(ds.attrs.get('tool_mass', np.nan)):g} kg)")
    _axis(ax, ds)
    ax.legend(fontsize="small")
    return ax


def plot_impedance(ds: xr.Dataset, *, part: str = "modulus", ax=None):
    """Driving-point mechanical impedance ``F / V_d`` vs frequency: modulus [N s/m] (log) or phase [deg].

    Examples
    --------
    >>> from harmonic.responses import responses
    >>> ds = responses("all", np.geomspace(5, 1000, 40), tool_mass=0.0)
    >>> ax = plot_impedance(ds)
    >>> ax.get_ylabel(), len(ax.get_lines())
    ('|Driving-point impedance| [N s/m]', 5)
    >>> plot_impedance(ds, part="phase").get_ylabel()
    'Phase of the driving-point impedance [deg]'
    """
    return _complex(ax, ds, "impedance", part, "Driving-point impedance", "N s/m")


def plot_apparent_mass(ds: xr.Dataset, *, part: str = "modulus", ax=None):
    """Apparent mass ``F / A_d`` vs frequency: modulus [kg] (log) or phase [deg].

    Examples
    --------
    >>> from harmonic.responses import responses
    >>> plot_apparent_mass(responses("iso10068-z", [10.0, 100.0])).get_ylabel()
    '|Apparent mass| [kg]'
    """
    return _complex(ax, ds, "apparent_mass", part, "Apparent mass", "kg")


def plot_absorbed_segment(ds: xr.Dataset, segment: str, *, ax=None):
    """Time-mean power absorbed in one body segment's dampers [W] vs frequency, one curve per variant.

    Examples
    --------
    >>> from harmonic.responses import responses
    >>> ax = plot_absorbed_segment(responses("all", np.geomspace(5, 1000, 40)), "hand-tool")
    >>> ax.get_ylabel()
    'Absorbed power, time mean [W]'
    """
    if segment not in SEGMENTS:
        raise HarmonicError(f"segment must be one of {', '.join(SEGMENTS)}, got {segment!r}")
    from .common import axes as _axes

    ax = _axes(ax)
    _lines(ax, ds, ds.absorbed_segment.sel(segment=segment))
    ax.set_yscale("log")
    ax.set_ylabel("Absorbed power, time mean [W]")
    ax.set_title(f"Absorbed in {segment} ({_excitation(ds)})")
    _axis(ax, ds)
    ax.legend(fontsize="small")
    return ax


def plot_input_power(ds: xr.Dataset, *, ax=None):
    """Time-mean input power ``<F z'_d>`` [W] (solid) and its part absorbed in each body segment (dashed) vs frequency.

    The body's power: what the tool puts in and where it is dissipated (the sum of
    the segments equals the input, First Principle). One colour per variant.

    Examples
    --------
    >>> from harmonic.responses import responses
    >>> ax = plot_input_power(responses("iso10068-z", np.geomspace(5, 1000, 40)))
    >>> ax.get_ylabel(), len(ax.get_lines())
    ('Time-mean power [W]', 4)
    """
    from .common import axes as _axes

    ax = _axes(ax)
    styles = ("--", "-.", ":")
    for i, v in enumerate(ds.variant.values):
        one = ds.sel(variant=v)
        ax.plot(ds.frequency.values, one.input_power.values, color=f"C{i}", lw=1.8, label=f"{v}: input")
        for k, s in enumerate(SEGMENTS):
            y = one.absorbed_segment.sel(segment=s).values
            if np.isfinite(y).any():
                ax.plot(ds.frequency.values, y, color=f"C{i}", lw=1.0, ls=styles[k % 3],
                        label=f"{v}: absorbed, {s}")
    ax.set_yscale("log")
    ax.set_ylabel("Time-mean power [W]")
    ax.set_title(f"Input power and the power absorbed per body segment ({_excitation(ds)})")
    _axis(ax, ds)
    ax.legend(fontsize="x-small", ncol=max(1, ds.sizes["variant"] // 3))
    return ax


def plot_transmissibility(ds: xr.Dataset, variant: str, *, ax=None):
    """Transmissibility ``|V_j / V_d|`` [1] of every point of one variant vs frequency (the drive point is 1).

    Examples
    --------
    >>> from harmonic.responses import responses
    >>> ax = plot_transmissibility(responses("iso10068-z", np.geomspace(5, 1000, 40)), "iso10068-z")
    >>> ax.get_ylabel(), len(ax.get_lines())
    ('Transmissibility |V_j / V_drive| [1]', 3)
    """
    from .common import axes as _axes

    if variant not in ds.variant.values:
        raise HarmonicError(f"variant {variant!r} is not in the data ({', '.join(map(str, ds.variant.values))})")
    ax = _axes(ax)
    one = ds.sel(variant=variant)
    for i, p in enumerate(one.point.values):
        t = abs(one.transmissibility.sel(point=p)).values
        if np.all(np.isnan(t)):
            continue
        ax.plot(ds.frequency.values, t, color=f"C{i}", label=f"z{p}: {one.point_name.sel(point=p).item()}")
    ax.set_yscale("log")
    ax.set_ylabel("Transmissibility |V_j / V_drive| [1]")
    ax.set_title(f"{variant}: transmissibility from the drive point (z{int(one.drive_point)})")
    _axis(ax, ds)
    ax.legend(fontsize="small")
    return ax


def figures_of_responses(ds: xr.Dataset, out) -> list[Path]:
    """Write the figures of a response Dataset to the directory ``out``; return their paths.

    ``power.png`` first (input power and the power absorbed per body segment,
    :func:`plot_input_power`), ``transmissibility.png`` (one panel per variant, up to
    four), ``impedance.png`` (modulus and phase), ``apparent-mass.png`` (modulus and
    phase) and ``absorbed-segments.png`` (one panel per body segment). Checked
    first (:func:`check_responses`); if drawing fails, the files written are removed.

    Examples
    --------
    >>> import tempfile
    >>> from harmonic.responses import responses
    >>> ds = responses("all", np.geomspace(5, 1000, 30))
    >>> [p.name for p in figures_of_responses(ds, tempfile.mkdtemp())]
    ['power.png', 'transmissibility.png', 'impedance.png', 'apparent-mass.png', 'absorbed-segments.png']
    """
    from .common import write_figures

    check_responses(ds)
    variants = [str(v) for v in ds.variant.values][:4]
    panels = [("power.png", [lambda a: plot_input_power(ds, ax=a)]),
              ("transmissibility.png", [lambda a, v=v: plot_transmissibility(ds, v, ax=a) for v in variants]),
              ("impedance.png", [lambda a: plot_impedance(ds, ax=a), lambda a: plot_impedance(ds, part="phase", ax=a)]),
              ("apparent-mass.png", [lambda a: plot_apparent_mass(ds, ax=a),
                                     lambda a: plot_apparent_mass(ds, part="phase", ax=a)]),
              ("absorbed-segments.png", [lambda a, s=s: plot_absorbed_segment(ds, s, ax=a) for s in SEGMENTS])]
    return write_figures(out, panels)
