"""Figures of a fit: the measured curves against the fitted model's, modulus and phase.

Every function takes the data (a :attr:`harmonic.FitResult.residual` Dataset) and
optional axes, and returns them, labelled in units; matplotlib is imported inside.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_fit", "save_fit_figure"]

_UNITS = {"impedance": "N s/m", "apparent_mass": "kg", "transmissibility": "1"}


def plot_fit(residual, *, ax=None, curves=None, model_curve=None):
    """Measured (markers) and fitted (lines) modulus [log] and phase [deg] of every curve of a fit.

    Parameters
    ----------
    residual : xarray.Dataset
        :attr:`harmonic.FitResult.residual` (``<curve>_measured``, ``<curve>_fitted``).
    ax : pair of Axes, optional, keyword-only
        The modulus and phase axes (default: a new figure with two panels).
    curves : list of str, optional, keyword-only
        The curves to draw (default: all).
    model_curve : dict, optional, keyword-only
        ``curve -> (frequency, values)``: a dense curve of the fitted model, drawn as
        the line instead of joining the fitted values at the data's frequencies.

    Returns
    -------
    (Axes, Axes)

    Examples
    --------
    >>> import numpy as np, xarray as xr, harmonic
    >>> from harmonic.fitkernel import model_curve
    >>> m = harmonic.load("iso10068-z", tool_mass=0.0)
    >>> f = np.array(harmonic.quantities.THIRD_OCTAVES)
    >>> d = xr.DataArray(model_curve(m, "impedance", f), coords={"frequency": f}, dims="frequency", name="z")
    >>> res = harmonic.fit(m, d, free=["z2-z3.c"])
    >>> mod, ph = plot_fit(res.residual)
    >>> mod.get_ylabel(), ph.get_ylabel()
    ('Modulus [N s/m]', 'Phase [deg]')
    """
    from .common import pyplot

    if ax is None:
        _, ax = pyplot().subplots(1, 2, figsize=(12, 4.5))
    mod, ph = ax
    names = curves or list(residual.attrs.get("curves", ()))
    units = set()
    for i, name in enumerate(names):
        q = residual.attrs.get(f"{name}_quantity", "impedance")
        units.add(_UNITS[q.split(":")[0]])
        meas = residual[f"{name}_measured"]
        ok = np.isfinite(meas.values)
        f = residual.frequency.values[ok]
        color = f"C{i}"
        label = name if name == q else f"{name} ({q})"
        mod.loglog(f, np.abs(meas.values[ok]), "o", color=color, label=f"{label}, measured")
        ph.semilogx(f, np.degrees(np.angle(meas.values[ok])), "o", color=color)
        if model_curve and name in model_curve:
            fd, vd = model_curve[name]
        else:
            fd, vd = f, residual[f"{name}_fitted"].values[ok]
        mod.loglog(fd, np.abs(vd), "-", color=color, label=f"{label}, fitted model")
        ph.semilogx(fd, np.degrees(np.angle(vd)), "-", color=color)
        db, deg = residual.attrs.get(f"{name}_rms_db"), residual.attrs.get(f"{name}_rms_deg")
        if db is not None:
            mod.plot([], [], " ", label=f"{name}: RMS error {db:.3g} dB, {deg:.3g} deg")
    mod.set_ylabel(f"Modulus [{units.pop()}]" if len(units) == 1 else "Modulus [SI]")
    ph.set_ylabel("Phase [deg]")
    for a in ax:
        a.set_xlabel("Frequency [Hz]")
        a.grid(True, which="both", alpha=0.3)
    mod.legend(fontsize="small")
    return mod, ph


def save_fit_figure(residual, path, *, model_curve=None, title: str = "") -> None:
    """Draw :func:`plot_fit` into a new figure and save it as ``path`` (atomically, through harmonic.io)."""
    from pathlib import Path

    from ..io import publish_file
    from .common import pyplot

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    plot_fit(residual, ax=axes, model_curve=model_curve)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    try:
        publish_file(path, lambda tmp: fig.savefig(tmp, format=path.suffix.lstrip(".") or "png", dpi=110))
    finally:
        plt.close(fig)
