"""What every figure shares: pyplot on the Agg backend without a display, new axes, atomic figure writing.

matplotlib is imported only inside :func:`pyplot`, so importing :mod:`harmonic.plot`
does not import it. The ISO 10068 validity range (10-500 Hz) is marked on frequency
axes by :func:`mark_iso_range` where :func:`is_iso` says a variant is an ISO 10068 model.

Examples
--------
>>> ISO_RANGE
(10.0, 500.0)
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["pyplot", "axes", "write_figures", "Staged", "mark_iso_range", "is_iso", "log_labels", "ISO_RANGE", "DENSE"]

#: Frequency range [Hz] in which ISO 10068 defines the hand-arm impedance.
ISO_RANGE = (10.0, 500.0)

#: Sweeps with more frequencies than this are drawn as curves; fewer as markers.
DENSE = 12

def pyplot():
    """``matplotlib.pyplot``, with the non-interactive Agg backend when there is no display."""
    import matplotlib

    if ("matplotlib.pyplot" not in sys.modules and not os.environ.get("MPLBACKEND")
            and not os.environ.get("DISPLAY") and sys.platform.startswith("linux")):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_SUPERSCRIPT = str.maketrans("0123456789-", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079\u207b")


def _plain_power(text: str) -> str:
    """``$\\mathdefault{2\\times10^{-3}}$`` -> ``2×10⁻³`` (plain text, unicode superscripts); other text unchanged."""
    import re

    m = re.fullmatch(r"\$\\mathdefault\{(?:(-?[0-9.]+)\\times)?(-?)(10)\^\{(-?[0-9]+)\}\}\$", text)
    if m is None:
        return text
    coefficient, sign, base, exponent = m.groups()
    times = coefficient + "\u00d7" if coefficient else ""
    return times + ("\u2212" if sign else "") + base + exponent.translate(_SUPERSCRIPT)


def log_labels(axis):
    """Label a log ``axis`` (``ax.xaxis`` or ``ax.yaxis``) as matplotlib does, ``10³`` and ``2×10¹``, in plain text.

    matplotlib's log tick labels are mathtext (``$10^{3}$``), whose parsing and
    layout is about a tenth of drawing a sweep's figures; the same labels in
    unicode superscripts are drawn as ordinary text and look the same. Returns ``axis``.

    Examples
    --------
    >>> ax = pyplot().subplots()[1]
    >>> _ = ax.set_yscale("log")
    >>> _ = log_labels(ax.yaxis)
    >>> ax.yaxis.get_major_formatter()(1e-3), ax.yaxis.get_minor_formatter()(20.0)
    ('10\u207b\u00b3', '2\u00d710\u00b9')
    """
    from matplotlib.ticker import LogFormatterSciNotation

    class PlainLog(LogFormatterSciNotation):
        def __call__(self, x, pos=None):
            return _plain_power(super().__call__(x, pos))

    axis.set_major_formatter(PlainLog())
    axis.set_minor_formatter(PlainLog(labelOnlyBase=False))
    return axis


def axes(ax):
    """``ax``, or the Axes of a new figure (7 x 4.5 in) when it is None."""
    if ax is None:
        return pyplot().subplots(figsize=(7, 4.5))[1]
    return ax


def mark_iso_range(ax, *, label: bool = True, style: str = "band"):
    """Mark the frequencies outside ISO 10068's validity range (10-500 Hz) on a frequency axis.

    ``style="band"`` shades them (behind the curves); ``style="lines"`` draws dashed
    lines at 10 and 500 Hz on top (for filled plots). The legend entry is added once.

    Examples
    --------
    >>> ax = pyplot().subplots()[1]
    >>> _ = ax.set_xscale("log"); _ = ax.set_xlim(1, 1000)
    >>> mark_iso_range(ax) is ax
    True
    """
    lo, hi = ISO_RANGE
    xmin, xmax = ax.get_xlim()
    text = "outside ISO 10068 range (10-500 Hz)" if style == "band" else "ISO 10068 range 10-500 Hz"
    labelled = any(a.get_label() == text for a in (*ax.patches, *ax.lines))
    first = text if label and not labelled else None
    if style == "lines":
        for x in ISO_RANGE:
            if xmin < x < xmax:
                ax.axvline(x, color="black", ls="--", lw=1.0, zorder=5, label=first)
                first = None
    else:
        kw = dict(color="0.85", alpha=0.5, zorder=0, lw=0)
        if xmin < lo:
            ax.axvspan(xmin, lo, label=first, **kw)
        if xmax > hi:
            ax.axvspan(hi, xmax, **kw)
    ax.set_xlim(xmin, xmax)
    return ax


def is_iso(ds: xr.Dataset, variant=None) -> bool:
    """Whether ``variant`` (None: every variant of ``ds``) is an ISO 10068 model, whose validity range is 10-500 Hz.

    Examples
    --------
    >>> import harmonic
    >>> ds = harmonic.sweep(["iso10068-z", "dong2007-v1"], [16.0])
    >>> is_iso(ds, "iso10068-z"), is_iso(ds, "dong2007-v1"), is_iso(ds)
    (True, False, False)
    """
    variants = [variant] if variant is not None else [str(v) for v in ds.variant.values]
    names = dict(zip(map(str, ds.variant.values), map(str, ds.model_name.values))) if "model_name" in ds.coords \
        else {}
    return all(str(v).startswith("iso10068") or "ISO 10068" in names.get(str(v), "") for v in variants)


class Staged:
    """Figures saved under temporary names in their directory and published by rename only when all are complete.

    ``with Staged(out) as stage: fig.savefig(stage("total.png"), format="png")``:
    each ``stage(name)`` is a temporary path next to ``out/name``; leaving the
    block normally renames them all onto their final names (the atomic publish
    of :mod:`harmonic.io`, the mode of a file replaced kept); an error or a
    signal removes the temporary files and leaves the previous figures as they were.
    ``stage.paths`` lists the final paths.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> with Staged(d) as stage:
    ...     _ = open(stage("a.png"), "w").write("x")
    >>> os.listdir(d), [p.name for p in stage.paths]
    (['a.png'], ['a.png'])
    """

    def __init__(self, out):
        from pathlib import Path

        self.out = Path(out)
        self.paths: list = []
        self._temps: list = []

    def __call__(self, name: str):
        from ..io.atomic import _temp_name

        final = self.out / name
        temp = _temp_name(final, "tmp")
        self.paths.append(final)
        self._temps.append(temp)
        return temp

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        from ..io.atomic import _remove, publish

        if kind is None:
            try:
                for temp, final in zip(self._temps, self.paths):
                    publish(temp, final)
            except BaseException:
                for temp in self._temps:
                    _remove(temp)
                raise
            return False
        for temp in self._temps:
            _remove(temp)
        return False


def write_figures(out, figures, *, panel: tuple[float, float] = (6.5, 4.5)) -> list:
    """Write figures of one row of panels each to the directory ``out``; return their paths.

    ``figures`` is a list of ``(file name, [draw, ...])``: each ``draw(ax)`` fills one
    panel of size ``panel`` [inches]. The figures are saved under temporary names
    and renamed onto their names when all are complete (:class:`Staged`): if drawing
    or saving fails, or a signal comes, the previous figures stay as they were.

    Examples
    --------
    >>> import tempfile
    >>> [p.name for p in write_figures(tempfile.mkdtemp(), [("a.png", [lambda ax: ax.plot([0, 1])])])]
    ['a.png']
    """
    from pathlib import Path

    plt = pyplot()
    with Staged(Path(out)) as stage:           # the previous figures stay until all new ones are complete
        for name, draws in figures:
            fig, axes = plt.subplots(1, len(draws), figsize=(panel[0] * len(draws), panel[1]), squeeze=False)
            try:
                for ax, draw in zip(axes.ravel(), draws):
                    draw(ax)
                fig.tight_layout()
                fig.savefig(stage(name), dpi=110, format="png")
            finally:
                plt.close(fig)
    return stage.paths
