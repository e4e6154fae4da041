"""Comparison of models the way the paper does it (section 4).

- ``IP`` (eq. 4.1): for each kind of power, the sum over the points of the RMS
  power of a variant relative to the reference model, in percent.
- ``IG`` (eq. 4.8): the same for the total (the three kinds together).
- ``relative_error``: ``|IG - 100 %|`` (Table 5).
- ``segment_share`` (eq. 4.9, Fig. 5): the share of the total power on each body
  segment; the points of one segment are summed, so Dong's z3 and z4 make the
  paper's "theoretical point" compared with ISO's z3.
- :func:`resonances` (Table 4): the "resonant frequency of subsystem j",
  ``sqrt(K_jj / M_jj) / 2 pi``, the tool mass included in ``M_jj`` on the drive point.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .assemble import diagonals
from .catalog import REFERENCE
from .errors import HarmonicError
from .model import SEGMENTS
from .engine.products import KINDS
from .sweep import model_arrays, resolve_variants, sweep

__all__ = ["compare", "resonances"]


def _reference(ds: xr.Dataset, reference: str) -> xr.Dataset:
    if reference in ds.variant.values:
        return ds.sel(variant=reference)
    extra = [d for d in ds.total.dims if d not in ("variant", "frequency")]
    if extra:
        raise HarmonicError(f"compare: reference {reference!r} is not in this study (dims {', '.join(extra)}); "
                            "include it in the variants so that it sees the same parameter values")
    attrs = {k: ds.attrs.get(k) for k in ("force_amplitude", "tool_mass", "measure")}
    given = "acceleration" if ds.attrs.get("excitation") == "acceleration" else "force_amplitude"
    if attrs["measure"] not in ("steady", "window") or (attrs["measure"] == "window") != ("window" in ds.attrs) \
            or np.ndim(attrs["tool_mass"]) != 0 or ds.attrs.get(given) is None:
        raise HarmonicError(f"compare: reference {reference!r} is not in the Dataset, and its attrs (measure, "
                            "window, force_amplitude, one tool_mass) do not say how to sweep it: include it in "
                            "the variants")
    if ds.attrs.get("excitation") == "acceleration":     # a prescribed drive-point acceleration (issue 11)
        how = {"acceleration": ds.attrs["acceleration"]}
    else:
        how = {"force": attrs["force_amplitude"]}
    ref = sweep(reference, ds.frequency.values, tool_mass=attrs["tool_mass"], window=ds.attrs.get("window"), **how)
    return ref.sel(variant=ref.variant.values[0])


def compare(ds: xr.Dataset, *, reference: str = REFERENCE) -> xr.Dataset:
    """IP per kind (eq. 4.1), IG (eq. 4.8), |IG - 100| (Table 5) and segment shares (eq. 4.9).

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`harmonic.sweep`.
    reference : str, keyword-only
        The reference variant (default ``iso10068-z``, the paper's). If it is not
        in a plain sweep ``ds`` it is swept with the same force, tool mass and
        measure; a study (extra dims) must include it.

    Returns
    -------
    xarray.Dataset
        ``ip`` (kind, variant, frequency) [%], ``ig`` (variant, frequency) [%],
        ``relative_error`` (variant, frequency) [%], ``segment_share``
        (variant, frequency, segment) [%]. Extra dims of a study (parameters,
        samples) are carried through.

    Examples
    --------
    The paper's Table 5 from the 300 s window:

    >>> from harmonic import sweep
    >>> c = compare(sweep("all", [16, 30, 60, 90], window=300.0))
    >>> c.relative_error.sel(variant="dong2007-v2").values.round(0)
    array([ 2., 47., 14.,  2.])
    """
    from .sweep import check_sweep

    if not isinstance(ds, xr.Dataset) or "variant" not in ds.dims or "inertia" not in ds:
        raise HarmonicError("compare needs a Dataset from harmonic.sweep (with variant and power variables)")
    check_sweep(ds, name="compare: the Dataset", extra_dims=True)
    if "point_segment" not in ds.coords:
        raise HarmonicError("compare: the Dataset has no 'point_segment' coordinate (variant, point): read it with "
                            "harmonic.io.read, or sweep it again with harmonic.sweep")
    if not isinstance(reference, str):
        raise HarmonicError(f"compare: reference must be a variant name, got {reference!r}")
    ref = _reference(ds, str(reference))
    kind = xr.DataArray(list(KINDS), dims="kind", attrs={"long_name": "Kind of power"})
    sums = xr.concat([ds[k].sum("point", skipna=True) for k in KINDS], dim=kind)
    ref_sums = xr.concat([ref[k].sum("point", skipna=True) for k in KINDS], dim=kind)
    ip = 100.0 * sums / ref_sums
    ig = 100.0 * ds.total / ref.total
    segment = xr.DataArray(list(SEGMENTS), dims="segment", attrs={"long_name": "Body segment"})
    seg = xr.concat([ds.share.where(ds.point_segment == s).sum("point", skipna=True) for s in SEGMENTS], dim=segment)
    has = xr.concat([(ds.point_segment == s).any("point") for s in SEGMENTS], dim=segment)
    seg = seg.where(has)
    out = xr.Dataset(
        {
            "ip": (ip.dims, ip.values, {"long_name": "Power relative to the reference, per kind (eq. 4.1)",
                                        "units": "%"}),
            "ig": (ig.dims, ig.values, {"long_name": "Total power relative to the reference (eq. 4.8)",
                                        "units": "%"}),
            "relative_error": (ig.dims, np.abs(ig.values - 100.0),
                               {"long_name": "Relative error |IG - 100 %| (Table 5)", "units": "%"}),
            "segment_share": (seg.transpose("variant", ..., "frequency", "segment").dims,
                              seg.transpose("variant", ..., "frequency", "segment").values,
                              {"long_name": "Share of the total power on the body segment (eq. 4.9)",
                               "units": "%"}),
        },
        coords={**{k: v for k, v in ds.coords.items() if k not in ("point", "point_name", "point_id", "point_segment")
                   and "point" not in v.dims},
                "kind": kind, "segment": segment},
        attrs={**ds.attrs, "kind": "compare", "compared": str(ds.attrs.get("kind", "sweep")),
               "reference": str(reference)},
    )
    return out


def resonances(variants="all", *, tool_mass: float = 6.0) -> xr.DataArray:
    """Resonant frequency of each subsystem, ``sqrt(K_jj / M_jj) / 2 pi`` [Hz] (Table 4).

    Examples
    --------
    >>> resonances("iso10068-z").values.round(2)
    array([[ 51.33, 107.96,   4.73]])
    """
    models = resolve_variants(variants, tool_mass=tool_mass)
    nmax = max(m.n for m in models)
    out = np.full((len(models), nmax), np.nan)
    for i, model in enumerate(models):
        m, C, K = model_arrays(model)
        _, Kd = diagonals(C, K)
        out[i, : model.n] = np.sqrt(Kd / m) / (2.0 * np.pi)
    return xr.DataArray(out, dims=("variant", "point"),
                        coords={"variant": [m.id or m.name for m in models], "point": np.arange(1, nmax + 1)},
                        name="resonance",
                        attrs={"long_name": "Resonant frequency of subsystem j, sqrt(K_jj/M_jj)/2pi (Table 4)",
                               "units": "Hz", "tool_mass": tool_mass})
