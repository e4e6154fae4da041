"""Cross-check of harmonic's closed forms against the time-domain simulation.

For every case (variant x frequency) and every kind of power the relative
difference ``numeric / closed - 1`` is taken, point by point, for

- ``window``: :func:`validation.simulate` over ``[0, T]`` from rest against
  ``harmonic.sweep(window=T)`` (the paper's protocol, closed form by exponential
  sums);
- ``steady``: the simulation's late window (whole periods after the transient
  has decayed, :mod:`validation.simulate`) against ``harmonic.sweep(window=None)``;

and, to put the solver error in proportion, the start-up transient itself
(``transient``: closed window / closed steady - 1) and the paper's Table 5
(``|IG - 100 %|``, eq. 4.8) from each source. With the tight settings the
differences must stay within :data:`TOLERANCES`.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

import harmonic
from harmonic import REFERENCE, HarmonicError
from harmonic.engine.products import KINDS
from harmonic.sweep import PAPER_FREQUENCIES, resolve_variants

from .simulate import Settings, resolve_settings, simulate

__all__ = ["CrossCheck", "crosscheck", "relative_difference", "TOLERANCES", "QUICK", "FULL", "ALL_KINDS",
           "NEGLIGIBLE"]

#: Largest relative differences allowed with the tight settings: numeric window vs closed window, late vs steady.
TOLERANCES = {"window": 1e-5, "steady": 1e-6}

#: The paper's 20 cases: five systems at four frequencies, 300 s from rest.
FULL = {"variants": "all", "frequency": PAPER_FREQUENCIES, "duration": 300.0}

#: The quick check used by the test suite: 4 cases, 20 s (the slowest ISO mode decays by exp(-30) in 17 s).
QUICK = {"variants": ("iso10068-z", "dong2007-v1"), "frequency": (16.0, 90.0), "duration": 20.0}

#: The three kinds and their sum.
ALL_KINDS = (*KINDS, "total")


#: Powers below this fraction of their case's total are round-off for both methods (compared as 0).
NEGLIGIBLE = 1e-12


def relative_difference(a, b, *, floor=0.0):
    """``(a - b) / max(|b|, floor)`` elementwise; 0 where a == b, inf where only b is 0; NaN stays NaN.

    ``floor`` (broadcast) is the size below which a power counts as zero, so that a
    point the force cannot reach (closed form ~1e-33 W, numeric exactly 0) does not
    count as a 100 % difference.

    Examples
    --------
    >>> relative_difference(np.array([1.1, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])).round(12)
    array([0.1, 0. , inf])
    >>> relative_difference([0.0, 2e-3], [1e-33, 1e-3], floor=1e-12).round(12).tolist()
    [-0.0, 1.0]
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    floor = np.asarray(floor, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = (a - b) / np.maximum(np.abs(b), floor)
    out = np.where(a == b, 0.0, out)
    return np.where(np.isnan(a) | np.isnan(b), np.nan, out)


def _per_kind(num: xr.Dataset, ref: xr.Dataset, suffix: str = "") -> xr.DataArray:
    """Signed relative differences (kind, variant, frequency, point), kind over the three kinds.

    Powers below :data:`NEGLIGIBLE` times the reference case total count as 0.
    """
    kind = xr.DataArray(list(KINDS), dims="kind")
    floor = NEGLIGIBLE * ref.total.values[..., None]
    return xr.concat([xr.DataArray(relative_difference(num[k + suffix].values, ref[k].values, floor=floor),
                                   dims=num[k].dims, coords=num[k].coords) for k in KINDS], dim=kind)


def _max_abs(per_point: xr.DataArray, num_total, ref_total) -> xr.DataArray:
    """Max over points of |difference| per kind, plus the total (kind = 4 kinds, variant, frequency)."""
    worst = abs(per_point).max("point", skipna=True)
    tot = xr.DataArray(np.abs(relative_difference(num_total, ref_total)), dims=("variant", "frequency"),
                       coords={"variant": worst.variant, "frequency": worst.frequency})
    return xr.concat([worst, tot.expand_dims(kind=["total"])], dim="kind").assign_coords(kind=list(ALL_KINDS))


def _share_of_total(num: xr.Dataset, ref: xr.Dataset, suffix: str = "") -> xr.DataArray:
    """Max over points and kinds of ``|num - ref|`` relative to the reference's case total (variant, frequency)."""
    dev = xr.concat([abs(num[k + suffix] - ref[k]).max("point", skipna=True) for k in KINDS], dim="kind").max("kind")
    return xr.DataArray((dev / ref.total).values, dims=("variant", "frequency"),
                        coords={"variant": ref.variant.values, "frequency": ref.frequency.values})


@dataclass(frozen=True)
class CrossCheck:
    """The result of :func:`crosscheck`.

    Attributes
    ----------
    numeric : dict of str to xarray.Dataset
        :func:`validation.simulate` results by settings name.
    window, steady : xarray.Dataset
        ``harmonic.sweep(window=T)`` and ``harmonic.sweep(window=None)``.
    differences : xarray.Dataset
        ``window``, ``steady`` (settings, kind, variant, frequency, point): signed
        relative differences numeric / closed - 1; ``window_max``, ``steady_max``
        (settings, kind, variant, frequency): their max |.| over the points, kind
        including ``total``; ``transient``, ``transient_max``: the same for closed
        window vs closed steady (no settings dim); ``window_share``, ``steady_share``
        (settings, variant, frequency) and ``transient_share`` (variant, frequency): the largest
        absolute difference of a point's power relative to the case total; ``table5`` (source, variant,
        frequency): ``|IG - 100|`` [%] (eq. 4.8) when the reference is among the
        variants.
    duration : float
        The window T [s].
    elapsed : float
        Wall time of the whole cross-check [s].
    tolerances : dict
        Limits for the settings named ``"tight"``.
    """

    numeric: dict
    window: xr.Dataset
    steady: xr.Dataset
    differences: xr.Dataset
    duration: float
    elapsed: float
    tolerances: dict = field(default_factory=lambda: dict(TOLERANCES))

    @property
    def checked(self) -> tuple[str, ...]:
        """The settings the tolerances apply to (those named ``"tight"``)."""
        return tuple(s for s in self.numeric if s == "tight")

    def worst(self, settings: str, comparison: str) -> float:
        """Largest |relative difference| of a settings over all cases, points and kinds."""
        return float(self.differences[f"{comparison}_max"].sel(settings=settings).max())

    def failures(self) -> list[str]:
        """One line per comparison of a checked setting that exceeds its tolerance (empty when all pass)."""
        out = []
        for s in self.checked:
            for comparison, tol in self.tolerances.items():
                d = self.differences[f"{comparison}_max"].sel(settings=s)
                for k, v, f in zip(*np.nonzero(~(d.values <= tol))):     # NaN fails too
                    out.append(f"{s} {comparison}: {d.variant.values[v]} at {d.frequency.values[f]:g} Hz, "
                               f"{d.kind.values[k]}: {d.values[k, v, f]:.3g} > {tol:g}")
        return out

    @property
    def passed(self) -> bool:
        """True when every checked difference is within its tolerance."""
        return not self.failures()

    def figure_case(self, settings: str | None = None) -> tuple[str, float, int]:
        """``(variant, frequency, point)`` where the start-up transient's elastic power matters most.

        The largest ``(window RMS - late RMS) / late total`` of the elastic power in the
        simulation: the point whose start-up transient changes its case's total most.
        """
        ds = self.numeric[settings or next(iter(self.numeric))]
        effect = ((ds.elasticity - ds.elasticity_late) / ds.total_late).fillna(-np.inf)
        v, f, p = np.unravel_index(int(effect.values.argmax()), effect.shape)
        return str(ds.variant.values[v]), float(ds.frequency.values[f]), int(ds.point.values[p])


def _table5(sources: dict[str, xr.Dataset], variants) -> xr.DataArray | None:
    if REFERENCE not in list(variants):
        return None
    rows = [harmonic.compare(ds).relative_error for ds in sources.values()]
    return xr.concat(rows, dim=xr.DataArray(list(sources), dims="source")).assign_attrs(
        long_name="Relative error |IG - 100 %| (eq. 4.8, Table 5)", units="%")


def crosscheck(variants=None, frequency: Iterable[float] | float | None = None, duration: float | None = None, *,
               settings: Sequence[str | Settings] = ("tight", "paper"), quick: bool = False, force: float = 200.0,
               tool_mass: float = 6.0, series: bool = True, progress: bool = True) -> CrossCheck:
    """Simulate the cases and compare them with harmonic's closed forms.

    Parameters
    ----------
    variants, frequency, duration : optional
        The cases (as :func:`harmonic.sweep`) and the window T [s]. Defaults: the
        paper's 20 cases over 300 s (:data:`FULL`), or :data:`QUICK` with ``quick``.
    settings : sequence of {"tight", "paper"} or Settings, keyword-only
        Solver settings to run; the tolerances apply to ``"tight"``.
    quick : bool, keyword-only
        Use the quick defaults (4 cases, 20 s).
    force, tool_mass : float, keyword-only
        Force amplitude [N] and tool mass [kg].
    series : bool, keyword-only
        Keep the time series of the first settings (for the report's figure).
    progress : bool, keyword-only
        tqdm progress bars on stderr, on a terminal only (never lines in a pipe or a file).

    Returns
    -------
    CrossCheck

    Examples
    --------
    >>> from harmonic import Element, Model, Point
    >>> osc = Model(name="osc", id="osc", drive="z1", points=(Point("z1", "mass", 1.0),),
    ...             elements=(Element(("ground", "z1"), k=4000.0, c=20.0),))
    >>> check = crosscheck([osc], [10.0], 5.0, settings=["tight"], tool_mass=0.0, progress=False, series=False)
    >>> check.passed, check.worst("tight", "window") < 1e-8
    (True, True)
    """
    start = time.perf_counter()
    base = QUICK if quick else FULL
    variants = base["variants"] if variants is None else variants
    frequency = base["frequency"] if frequency is None else frequency
    duration = base["duration"] if duration is None else duration
    chosen = [resolve_settings(s) for s in settings]
    if not chosen:
        raise HarmonicError("settings: give at least one of tight, paper")
    names = [s.name for s in chosen]
    if len(set(names)) != len(names):
        raise HarmonicError(f"settings: {names!r} names a setting twice")
    numeric = {}
    for i, s in enumerate(chosen):
        numeric[s.name] = simulate(variants, frequency, duration, force=force, tool_mass=tool_mass, settings=s,
                                   series=series and i == 0, progress=progress)
    first = numeric[names[0]]
    variant_ids = list(first.variant.values)
    models = resolve_variants(variants, tool_mass=tool_mass)
    f = first.frequency.values
    window = harmonic.sweep(models, f, force=force, tool_mass=tool_mass, window=float(first.attrs["window"]))
    steady = harmonic.sweep(models, f, force=force, tool_mass=tool_mass)
    sdim = xr.DataArray(names, dims="settings")
    win = xr.concat([_per_kind(numeric[s], window) for s in names], dim=sdim)
    sty = xr.concat([_per_kind(numeric[s], steady, "_late") for s in names], dim=sdim)
    win_max = xr.concat([_max_abs(win.sel(settings=s), numeric[s].total.values, window.total.values)
                         for s in names], dim=sdim)
    sty_max = xr.concat([_max_abs(sty.sel(settings=s), numeric[s].total_late.values, steady.total.values)
                         for s in names], dim=sdim)
    share = xr.concat([_share_of_total(numeric[s], window) for s in names], dim=sdim)
    share_late = xr.concat([_share_of_total(numeric[s], steady, "_late") for s in names], dim=sdim)
    tra = _per_kind(window, steady)
    tra_max = _max_abs(tra, window.total.values, steady.total.values)
    unit = {"units": "1"}
    data = {
        "window": win.assign_attrs(long_name="Numeric / closed-form window - 1", **unit),
        "steady": sty.assign_attrs(long_name="Numeric late window / closed-form steady state - 1", **unit),
        "window_max": win_max.assign_attrs(long_name="Max over points of |numeric / window - 1|", **unit),
        "steady_max": sty_max.assign_attrs(long_name="Max over points of |numeric late / steady - 1|", **unit),
        "window_share": share.assign_attrs(long_name="Max over points and kinds of |numeric - window| / window "
                                                     "total", **unit),
        "steady_share": share_late.assign_attrs(long_name="Max over points and kinds of |numeric late - steady| "
                                                          "/ steady total", **unit),
        "transient_share": _share_of_total(window, steady).assign_attrs(
            long_name="Max over points and kinds of |window - steady| / steady total (closed)", **unit),
        "transient": tra.assign_attrs(long_name="Start-up transient: closed window / closed steady - 1", **unit),
        "transient_max": tra_max.assign_attrs(long_name="Max over points of |window / steady - 1| (closed)",
                                              **unit),
    }
    t5 = _table5({"window (closed)": window, "steady (closed)": steady,
                  **{f"window ({s})": numeric[s] for s in names}}, variant_ids)
    if t5 is not None:
        data["table5"] = t5
    diffs = xr.Dataset(data, attrs={"window": float(first.attrs["window"]), "window_units": "s"})
    return CrossCheck(numeric, window, steady, diffs, float(first.attrs["window"]), time.perf_counter() - start)
