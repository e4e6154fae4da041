"""A recording as the excitation of the body: prescribed handle acceleration, periodic or stationary reading.

:func:`harmonic.respond` with a :class:`~harmonic.Recording` prescribes the
recorded acceleration at the drive point (``quantity="acceleration"``), in one of
two readings, both named in the result (``recording_reading``):

- ``as_="periodic"``: the record is one period, ``f0 = rate / N``; its FFT lines
  ``k f0 <= fmax`` (and ``k < N / 2``) are the harmonics,
  ``A_k = 2 i c_k / N`` with ``c = rfft(a)`` (:meth:`harmonic.Periodic.from_samples`,
  the mean dropped). Exact for a record of whole periods: the result is that of
  :func:`harmonic.respond` with this :class:`~harmonic.Periodic` acceleration
  (the same numbers, bit for bit). H = the number of lines, the only truncation.
- ``as_="random"``: the record is stationary Gaussian; its Welch PSD
  (:mod:`harmonic.spectrum`) summed on the one-third-octave bands from ``fmin`` to
  ``fmax`` gives a :class:`~harmonic.RandomBands` acceleration with the band mean
  squares; the respond random path does the rest (spectral integrals to 1e-9).
  The Welch confidence interval of each band is carried to the input power
  (``input_power_low``/``_high``: every band at its bound together, a
  conservative interval, since the input power is linear in each band's PSD).

Tri-axial: ``respond({"x": "iso10068-x", "y": "iso10068-y", "z": "iso10068-z"},
recording)`` drives each axis's model with its own axis (ISO 10068 treats the
directions as independent). The result has an ``axis`` dimension (the variant
dimension of each axis's one model dropped, the model named in the coordinate ``axis_variant``) and
totals over the axes: ``a_hv`` (sqrt of the sum of a_hw^2), ``input_power_total``
and ``absorbed_segment_total`` (time-mean powers of independent axes add). A
single-axis recording drives any variants.

Examples
--------
>>> import numpy as np, harmonic
>>> t = np.arange(1000) / 1000.0
>>> r = harmonic.Recording(np.stack([np.sin(2 * np.pi * 20 * t), 2 * np.sin(2 * np.pi * 40 * t),
...                                  np.sin(2 * np.pi * 60 * t)]), 1000.0)
>>> ds = harmonic.respond({"x": "iso10068-x", "y": "iso10068-y", "z": "iso10068-z"}, r, as_="periodic", fmax=100.0)
>>> ds.sizes["axis"], float(ds.a_hv.squeeze().round(4))
(3, 0.8221)
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .errors import HarmonicError
from .excitation import Periodic, RandomBands
from .recording import Recording, band_edges

__all__ = ["as_excitation", "respond_recording", "READINGS"]

#: The readings of a recording as an excitation.
READINGS = ("periodic", "random")
_DEFAULT_FMAX = float(band_edges([31])[2][0])
_DEFAULT_FMIN = float(band_edges([8])[0][0])


def _reading(as_) -> str:
    if as_ not in READINGS:
        raise HarmonicError(f"as_ must be one of {', '.join(READINGS)} for a recording, got {as_!r}")
    return as_


def as_excitation(recording: Recording, *, as_: str = "random", axis: str | None = None, fmax: float | None = None,
                  fmin: float | None = None):
    """The excitation of one axis: ``(Periodic or RandomBands, info dict)`` (see the module docstring).

    ``info`` holds ``reading``, ``fmax`` and, for ``"random"``, ``low``/``high``:
    the Welch 95 % bounds of each band's PSD relative to its estimate (B,).

    Examples
    --------
    >>> t = np.arange(1000) / 1000.0
    >>> exc, info = as_excitation(Recording(np.sin(2 * np.pi * 50 * t), 1000.0), as_="periodic", fmax=100.0)
    >>> exc.fundamental, len(exc.harmonics), round(abs(exc.harmonics[49]), 12)
    (1.0, 100, 1.0)
    """
    _reading(as_)
    if axis is None:
        if len(recording.axes) != 1:
            raise HarmonicError(f"axis: the recording has {len(recording.axes)} axes ({', '.join(recording.axes)}); "
                                "choose one")
        axis = recording.axes[0]
    one = recording.select(axis)
    top = _DEFAULT_FMAX if fmax is None else fmax
    if not (isinstance(top, (int, float)) and np.isfinite(top) and top > 0):
        raise HarmonicError(f"fmax must be > 0 and finite Hz, got {fmax!r}")
    if as_ == "periodic":
        x = one.samples[0] * one.factor
        N = x.size
        f0 = one.rate / N
        H = min(int(np.floor(top / f0 * (1 + 1e-12))), (N - 1) // 2)
        if H < 1:
            raise HarmonicError(f"fmax {top:g} Hz is below the record's fundamental {f0:g} Hz (rate / samples)")
        return Periodic.from_samples(x, f0, harmonics=H, quantity="acceleration"), {"reading": as_, "fmax": H * f0}
    from .spectrum import spectrum

    bottom = _DEFAULT_FMIN if fmin is None else float(fmin)
    sp = spectrum(one)
    lo, hi = sp.band_lower.values, sp.band_upper.values
    keep = (lo >= bottom * (1 - 1e-9)) & (hi <= top * (1 + 1e-9)) & (hi <= one.rate / 2)
    if not keep.any():
        raise HarmonicError(f"no one-third-octave band lies in {bottom:g}-{top:g} Hz below half the rate")
    ms = sp.band_rms.sel(weighting="unweighted").values[0] ** 2
    rel_lo = (sp.band_rms_low.sel(weighting="unweighted").values[0] ** 2) / np.where(ms > 0, ms, 1.0)
    rel_hi = (sp.band_rms_high.sel(weighting="unweighted").values[0] ** 2) / np.where(ms > 0, ms, 1.0)
    bands = [(float(a), float(b), float(m / (b - a))) for a, b, m in zip(lo[keep], hi[keep], ms[keep])]
    return RandomBands(tuple(bands), quantity="acceleration"), {
        "reading": as_, "fmax": float(hi[keep][-1]), "low": rel_lo[keep], "high": rel_hi[keep],
        "segments": int(sp.attrs.get("segments", 0))}


def _one(respond, variants, recording: Recording, axis: str, as_: str, fmax, fmin, **kw):
    import xarray as xr

    exc, info = as_excitation(recording, as_=as_, axis=axis, fmax=fmax, fmin=fmin)
    ds = respond(variants, exc, **kw)
    ds = ds.assign_coords(excitation=("excitation", [f"recording {recording.name or ''} {axis} ({as_})"
                                                      .replace("  ", " ")], ds.excitation.attrs))
    if as_ == "random":
        L = info["low"].size
        li = ds.line_input_power.isel(line=slice(0, L))
        for key, name in (("low", "Lower"), ("high", "Upper")):
            v = (li * xr.DataArray(info[key], dims=("line",))).sum("line")
            ds[f"input_power_{key}"] = v.expand_dims(frequency=ds.frequency) \
                .transpose("variant", "excitation", "frequency")
            ds[f"input_power_{key}"].attrs = {"long_name": f"{name} 95 % bound of the input power (Welch bounds "
                                                           "of every band together)", "units": "W"}
    ds.attrs.update(recording=recording.name or "", recording_reading=as_, recording_axis=axis,
                    recording_fmax=info["fmax"], recording_fmax_units="Hz")
    return ds


def respond_recording(respond, variants, recording: Recording, *, as_: str | None = None, fmax: float | None = None,
                      fmin: float | None = None, tool_mass=None, window=None, static: bool = False):
    """:func:`harmonic.respond` of a recording (see the module docstring).

    ``respond`` is :func:`harmonic.respond` itself (passed in by it, so that this
    module does not import the one that calls it).
    """
    import xarray as xr

    as_ = _reading("random" if as_ is None else as_)
    if not isinstance(recording, Recording):
        raise HarmonicError(f"a mapping {{axis: model}} needs a Recording excitation, got {type(recording).__name__}")
    if window is not None:
        raise HarmonicError("window: not offered for a recording (a prescribed acceleration; the steady or "
                            "stationary reading is the one offered)")
    if static:
        raise HarmonicError("static: a recorded acceleration has no static force")
    kw = {"tool_mass": tool_mass}
    if not isinstance(variants, Mapping):
        if len(recording.axes) != 1:
            raise HarmonicError(f"variants: a {len(recording.axes)}-axis recording needs a model per axis, e.g. "
                                "{'x': 'iso10068-x', 'y': 'iso10068-y', 'z': 'iso10068-z'}")
        return _one(respond, variants, recording, recording.axes[0], as_, fmax, fmin, **kw)
    if not variants:
        raise HarmonicError("variants: the mapping {axis: model} is empty")
    parts = []
    for axis, model in variants.items():
        if axis not in recording.axes:
            raise HarmonicError(f"variants: axis {axis!r} is not in the recording (axes: {', '.join(recording.axes)})")
        if isinstance(model, (list, tuple)) or model == "all":
            raise HarmonicError(f"variants[{axis!r}]: one model per axis, got {model!r}")
        ds = _one(respond, model, recording, axis, as_, fmax, fmin, **kw)
        label = f"recording {recording.name or ''} ({as_})".replace("  ", " ")
        ds = ds.assign_coords(excitation=("excitation", [label], ds.excitation.attrs)).isel(variant=0)
        parts.append(ds.expand_dims({"axis": [axis]}))
    out = xr.concat(parts, dim="axis", coords="different", compat="equals", join="outer", data_vars="all")
    out = out.rename_vars(variant="axis_variant")   # the model of each axis: `variant` names only the dimension
    out["a_hv"] = np.sqrt((out.a_hw ** 2).sum("axis"))
    out["a_hv"].attrs = {"long_name": "Vibration total value sqrt(sum over axes of a_hw^2) (ISO 5349-1)",
                         "units": "m/s^2"}
    out["input_power_total"] = out.input_power.sum("axis")
    out["input_power_total"].attrs = {"long_name": "Time-mean input power summed over the axes", "units": "W"}
    out["absorbed_segment_total"] = out.absorbed_segment.sum("axis", min_count=1)
    out["absorbed_segment_total"].attrs = {"long_name": "Time-mean power absorbed by the body segment, summed over "
                                                        "the axes", "units": "W"}
    out.attrs = {**parts[0].attrs,      # the contract's attrs (tool mass, excitation, version) of the per-axis results
                 "title": "harmonic: response of the body to a recorded handle acceleration (per axis)", "kind": "respond",
                 "recording": recording.name or "", "recording_reading": as_,
                 "recording_fmax": float(_DEFAULT_FMAX if fmax is None else fmax), "recording_fmax_units": "Hz",
                 "measure": "steady" if as_ == "periodic" else "stationary"}
    out.attrs.pop("recording_axis", None)
    return out

