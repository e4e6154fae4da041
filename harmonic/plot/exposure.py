"""Figures of an exposure assessment and of the body driven by a recording.

- :func:`plot_band_spectra`: one-third-octave band RMS per axis, unweighted
  (solid) and Wh-weighted (dashed), of one task of :func:`harmonic.exposure`;
- :func:`plot_running`: the running a_hw per axis over the record;
- :func:`plot_absorbed_axes`: time-mean absorbed power per body segment and axis
  of a tri-axial :func:`harmonic.respond` of a recording;
- :func:`figures_of_exposure`: all of them as PNG files in a directory.

Examples
--------
>>> import numpy as np, harmonic
>>> t = np.arange(20_000) / 10_000.0
>>> r = harmonic.Recording(np.stack([np.sin(2 * np.pi * 50 * t)] * 3), 10_000.0)
>>> ax = plot_band_spectra(harmonic.exposure(r, durations=1.0))
>>> ax.get_ylabel()
'band RMS [m/s^2]'
"""

from __future__ import annotations

import numpy as np

from .common import axes, write_figures

__all__ = ["plot_band_spectra", "plot_running", "plot_absorbed_axes", "figures_of_exposure", "COLOURS"]

#: Colour of each axis.
COLOURS = {"x": "tab:blue", "y": "tab:orange", "z": "tab:green"}


def _colour(axis: str, i: int) -> str:
    return COLOURS.get(axis, f"C{i + 3}")


def plot_band_spectra(ds, *, task=0, ax=None):
    """Band RMS per axis of task ``task`` (index or name): unweighted solid, Wh dashed, Welch 95 % band shaded."""
    ax = axes(ax)
    one = ds.isel(task=task) if isinstance(task, int) else ds.sel(task=task)
    f = ds.band.values
    for i, a in enumerate(ds.axis.values):
        c = _colour(str(a), i)
        for w, style in (("unweighted", "-"), ("Wh", "--")):
            y = one.band_rms.sel(axis=a, weighting=w).values
            if not np.isfinite(y).any():
                continue
            ax.plot(f, y, style, color=c, marker="o" if w == "unweighted" else None, ms=3,
                    label=f"{a} {'unweighted' if w == 'unweighted' else 'Wh-weighted'}")
            if "band_rms_low" in one and w == "unweighted":
                ax.fill_between(f, one.band_rms_low.sel(axis=a, weighting=w).values,
                                one.band_rms_high.sel(axis=a, weighting=w).values, color=c, alpha=0.15, lw=0)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("one-third-octave band centre [Hz]")
    ax.set_ylabel("band RMS [m/s^2]")
    ax.set_title(f"{one.task.item()}: one-third-octave spectra")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return ax


def plot_running(ds, *, task=0, ax=None):
    """Running a_hw per axis of task ``task`` (index or name): steps over the blocks (linear averaging) or the
    exponential running value at the end of each block (``ds.attrs["running"] == "exponential"``)."""
    ax = axes(ax)
    one = ds.isel(task=task) if isinstance(task, int) else ds.sel(task=task)
    t = ds.block.values
    exponential = ds.attrs.get("running") == "exponential"
    for i, a in enumerate(ds.axis.values):
        y = one.running_a_hw.sel(axis=a).values
        if np.isfinite(y).any() and exponential:
            step = t[1] - t[0] if t.size > 1 else 1.0
            ax.plot(t + step, y, marker=".", color=_colour(str(a), i), label=f"{a}")
        elif np.isfinite(y).any():
            ax.step(t, y, where="post", color=_colour(str(a), i), label=f"{a}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("running a_hw [m/s^2]")
    ax.set_title(f"{one.task.item()}: {ds.running_a_hw.attrs.get('long_name', 'running a_hw')}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_absorbed_axes(ds, *, ax=None):
    """Absorbed power per body segment (groups) and axis (bars) of a tri-axial respond of a recording."""
    ax = axes(ax)
    seg = [str(s) for s in ds.segment.values]
    width = 0.8 / ds.sizes["axis"]
    x = np.arange(len(seg))
    for i, a in enumerate(ds.axis.values):
        y = ds.absorbed_segment.sel(axis=a).isel(excitation=0, frequency=0).values
        ax.bar(x + (i - (ds.sizes["axis"] - 1) / 2) * width, y, width, color=_colour(str(a), i),
               label=f"{a}: {ds.axis_variant.sel(axis=a).item()}")
    ax.set_xticks(x, seg)
    ax.set_ylabel("time-mean absorbed power [W]")
    ax.set_title(f"absorbed power per segment and axis ({ds.attrs.get('recording_reading', '')} reading)")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def figures_of_exposure(ds, out, *, respond=None, prefix: str = "") -> list:
    """Write ``spectra-N.png`` and ``running-N.png`` per task (and ``absorbed.png`` for ``respond``) to ``out``.

    Nothing is left behind if drawing fails midway.
    """
    jobs = []
    for i in range(ds.sizes["task"]):
        if "band_rms" in ds:
            jobs.append((f"{prefix}spectra-{i + 1}.png", [lambda ax, i=i: plot_band_spectra(ds, task=i, ax=ax)]))
        jobs.append((f"{prefix}running-{i + 1}.png", [lambda ax, i=i: plot_running(ds, task=i, ax=ax)]))
    if respond is not None:
        jobs.append((f"{prefix}absorbed.png", [lambda ax: plot_absorbed_axes(respond, ax=ax)]))
    return write_figures(out, jobs, panel=(8, 4.5))
