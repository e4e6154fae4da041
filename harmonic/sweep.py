"""Frequency sweeps over model variants: the only place arrays become a Dataset.

:func:`sweep` returns the Dataset of the data contract (DESIGN section 3):
dims ``variant``, ``frequency`` [Hz] and ``point`` (1-based), data variables
``inertia``, ``loss``, ``elasticity`` [W] (RMS power at each point),
``total`` [W] (their sum over the points), ``share`` [%] (eq. 4.9) and
``displacement`` [m] (complex amplitude, ``z(t) = Im(Z e^{i 2 pi f t})``), with
the coordinate ``point_name``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence

import numpy as np
import xarray as xr

from ._version import __version__
from .assemble import assemble
from .catalog import PAPER, load
from .errors import HarmonicError
from .model import Model
from .engine.compiled import use_compiled  # noqa: F401  (tests/test_pages.py)
from .pages import prefault
from .engine.products import KINDS, total_and_share
from .engine.steady import check_finite, steady_response, steady_response_many
from .engine.window import window_powers

__all__ = ["sweep", "resolve_variants", "check_frequency", "PAPER_FREQUENCIES", "model_arrays", "dataset"]

#: The four excitation frequencies of the paper's study [Hz] (section 4).
PAPER_FREQUENCIES = (16.0, 30.0, 60.0, 90.0)

_LONG = {
    "inertia": "RMS power of inertia",
    "loss": "RMS power of loss",
    "elasticity": "RMS power of elasticity",
}


def resolve_variants(variants, *, tool_mass: float = 6.0) -> list[Model]:
    """Models for ``"all"`` (the paper's five systems), a name, a path, a Model, or a list of them.

    A comma-separated string is split. Raises :class:`HarmonicError` naming an
    unknown variant.
    """
    if isinstance(variants, (str, os.PathLike, Model)):
        items: Sequence = [variants]
        if isinstance(variants, str):
            items = [v.strip() for v in variants.split(",") if v.strip()]
    else:
        items = list(variants)
    out: list[Model] = []
    for item in items:
        if isinstance(item, str) and item == "all":
            out.extend(load(name, tool_mass=tool_mass) for name in PAPER)
        else:
            out.append(load(item, tool_mass=tool_mass))
    if not out:
        raise HarmonicError(f"variants: no variant given ({variants!r})")
    ids = [m.id or m.name for m in out]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        raise HarmonicError(f"variants: {sorted(dup)[0]!r} given twice (variant names must be unique)")
    return out


def check_frequency(frequency) -> np.ndarray:
    """The frequencies [Hz] as a 1-D float array; each must be finite and > 0."""
    f = np.atleast_1d(np.asarray(frequency, dtype=float))
    if f.ndim != 1 or f.size == 0:
        raise HarmonicError(f"frequency must be a non-empty 1-D list of values in Hz, got shape {f.shape}")
    bad = ~(np.isfinite(f) & (f > 0))
    if bad.any():
        raise HarmonicError(f"frequency must be finite and > 0 Hz, got {float(f[bad][0])!r}")
    return f


def _check_scalar(value, name: str, *, allow_zero: bool) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise HarmonicError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise HarmonicError(f"{name} must be a number, got {value!r}") from None
    ok = math.isfinite(x) and (x >= 0 if allow_zero else x > 0)
    if not ok:
        raise HarmonicError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite, got {value!r}")
    return x


def model_arrays(model: Model):
    """``(m, C, K)`` of a model, the tool mass on the drive point: (n,), (n, n), (n, n)."""
    return assemble(model.masses, model.stiffnesses, model.dampings, model.incidence(),
                    drive=model.drive_index, tool_mass=model.tool_mass)


def _powers(model: Model, f: np.ndarray, force: float, window: float | None, out: dict) -> None:
    """Fill ``out``: displacement, the three RMS powers, share (views (F, n)) and total (F,) of one model."""
    m, C, K = model_arrays(model)
    fvec = np.zeros(model.n)
    fvec[model.drive_index] = force
    omega = 2.0 * np.pi * f
    if window is None:
        steady_response(m, C, K, omega, fvec, out=out)   # solve, powers, total, share in one chunked pass
        return
    p = window_powers(m, C, K, omega, fvec, window)       # solves Z on the way
    out["displacement"][...] = p["displacement"]
    for k in KINDS:
        out[k][...] = p[k]
    total_and_share(out)


def _problem(model: Model, i: int, omega, force: float, data: dict, disp, total, arrays=None):
    """``(m, C, K, omega, force, out)`` of variant ``i`` for :func:`harmonic.engine.steady.steady_response_many`."""
    m, C, K = model_arrays(model) if arrays is None else arrays
    fvec = np.zeros(model.n)
    fvec[model.drive_index] = force
    n = model.n
    out = {k: v[i, :, :n] for k, v in data.items()} | {"displacement": disp[i, :, :n], "total": total[i]}
    return m, C, K, omega, fvec, out


def _fill(model: Model, i: int, f, force: float, window, data: dict, disp, total, names, done=None,
          arrays=None) -> None:
    """Variant ``i`` of the sweep's arrays (views (F, n)), padded with NaN past the model's points.

    ``done``: the steady state's completion from :func:`harmonic.engine.steady.steady_response_many`
    (the kernel has run already); else computed here.
    """
    n = model.n
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):   # checked just below
            if done is not None:
                done()
            else:
                _powers(model, f, force, window,
                        {k: v[i, :, :n] for k, v in data.items()} | {"displacement": disp[i, :, :n], "total": total[i]})
    except np.linalg.LinAlgError:
        raise HarmonicError(f"{model.id or model.name!r}: the dynamic stiffness is singular at one of the "
                            "frequencies (an undamped resonance): the response is not finite") from None
    for v in data.values():
        v[i, :, n:] = np.nan
    disp[i, :, n:] = complex(np.nan, np.nan)
    names[i, :n] = model.labels
    m, C, K = model_arrays(model) if arrays is None else arrays
    fvec = np.zeros((1, n))
    fvec[0, model.drive_index] = force
    check_finite(m[None], C[None], K[None], f, fvec, {"total": total[i][None], "share": data["share"][i, :, :n][None]},
                 name=model.id or model.name)           # one-line error, or exact shares; never a silent NaN


def dataset(data_vars: dict, coords: dict, attrs: dict) -> xr.Dataset:
    """``xr.Dataset(data_vars, coords=coords, attrs=attrs)`` for ``(dims, values, attrs)`` tuples, built directly.

    The public constructor checks and aligns what is already consistent here
    (about 0.5 ms of a 1000-frequency sweep's 2 ms); this builds the variables and
    the default indexes of the dimension coordinates itself. Falls back to the
    public constructor if this xarray lacks the internals (the test suite checks
    that both give identical Datasets).
    """
    try:
        import pandas as pd

        variables = {k: xr.Variable(d, np.asarray(x), a, fastpath=True) for k, (d, x, a) in (data_vars | coords).items()}
        indexes = {}
        for name, (d, x, _) in coords.items():
            if d == name or d == (name,):
                x = np.asarray(x)
                idx = xr.indexes.PandasIndex(pd.Index(x), name, coord_dtype=x.dtype)
                indexes[name] = idx
                variables[name] = idx.create_variables({name: variables[name]})[name]
        return xr.Dataset._construct_direct(variables, set(coords), dims=None, attrs=dict(attrs), indexes=indexes)
    except Exception:      # pragma: no cover - other xarray versions
        return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def sweep(variants="all", frequency: Iterable[float] | float = PAPER_FREQUENCIES, *, force: float = 200.0,
          tool_mass: float = 6.0, window: float | None = None) -> xr.Dataset:
    """RMS power of inertia, loss and elasticity at every point, over frequency and variants.

    Parameters
    ----------
    variants : "all", str, path, Model or list of them
        ``"all"`` is the paper's study (``iso10068-z``, ``dong2007-v1`` ... ``v4``);
        catalog names and model-file paths may be mixed.
    frequency : float or sequence of float
        Excitation frequencies [Hz], each > 0 (default: the paper's 16, 30, 60, 90 Hz).
    force : float, keyword-only
        Amplitude F0 of the sine force on the drive point [N] (paper: 200 N).
    tool_mass : float, keyword-only
        Tool mass mN lumped on the drive point [kg] (paper: 6 kg).
    window : float or None, keyword-only
        None: steady state (RMS over one period of the periodic response).
        T [s]: RMS over [0, T] of the response from rest (the paper: 300 s).

    Returns
    -------
    xarray.Dataset
        See the module docstring. Global attrs: ``force_amplitude`` [N],
        ``tool_mass`` [kg], ``measure`` (``"steady"`` or ``"window"``),
        ``window`` [s] (window only) and ``harmonic_version``.

    Examples
    --------
    >>> ds = sweep("all", [16.0, 90.0], window=300.0)
    >>> ds.total.sel(variant="iso10068-z").values.round(2)
    array([117.7 ,   5.26])
    >>> ds.share.sel(variant="iso10068-z", frequency=16.0).values.round(1)
    array([39.9, 34.9, 25.2,  nan])
    """
    f = check_frequency(frequency)
    force = _check_scalar(force, "force", allow_zero=False)
    tool_mass = _check_scalar(tool_mass, "tool_mass", allow_zero=True)
    if window is not None:
        window = _check_scalar(window, "window", allow_zero=False)
    models = resolve_variants(variants, tool_mass=tool_mass)
    nmax = max(m.n for m in models)
    V, F = len(models), f.size
    # filled in place, no temporaries; point-major memory (each point's values contiguous over
    # frequency), presented as (variant, frequency, point): the compiled kernel writes unit-stride rows
    rows = [np.empty((V, nmax, F)) for _ in (*KINDS, "share")] + [np.empty((V, nmax, F), dtype=complex)]
    data = {k: r.transpose(0, 2, 1) for k, r in zip((*KINDS, "share"), rows)}
    disp = rows[-1].transpose(0, 2, 1)
    total = np.empty((V, F))
    names = np.full((V, nmax), "", dtype=object)
    done = [None] * V
    arrays = [model_arrays(model) for model in models]
    if window is None:           # every variant's steady state in one (threaded) pass of the kernel
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            omega = 2.0 * np.pi * f
            # before the compiled kernel's threads: fault the result pages in (see harmonic.pages)
            done = steady_response_many([_problem(model, i, omega, force, data, disp, total, arrays[i])
                                         for i, model in enumerate(models)],
                                        before_run=lambda: prefault([*rows, total]))
            del omega
    for i, model in enumerate(models):
        _fill(model, i, f, force, window, data, disp, total, names, done[i], arrays[i])
    share = data.pop("share")
    dims = ("variant", "frequency", "point")
    ds = dataset(
        {k: (dims, data[k], {"long_name": _LONG[k], "units": "W"}) for k in KINDS}
        | {
            "total": (("variant", "frequency"), total,
                      {"long_name": "Total RMS power (inertia + loss + elasticity, all points)", "units": "W"}),
            "share": (dims, share, {"long_name": "Share of the total power at the point (eq. 4.9)",
                                    "units": "%"}),
            "displacement": (dims, disp, {"long_name": "Complex displacement amplitude, z(t) = Im(Z exp(i 2 pi f t))",
                                          "units": "m"}),
        },
        {
            "variant": ("variant", [m.id or m.name for m in models], {"long_name": "Model variant"}),
            "frequency": ("frequency", f, {"long_name": "Excitation frequency", "units": "Hz"}),
            "point": ("point", np.arange(1, nmax + 1), {"long_name": "Point of reduction (1-based)"}),
            "point_name": (("variant", "point"), names.astype(str), {"long_name": "Point of reduction"}),
            "point_id": (("variant", "point"),
                         np.array([[*m.point_ids, *[""] * (nmax - m.n)] for m in models], dtype=str),
                         {"long_name": "Point id in the model file"}),
            "segment": (("variant", "point"),
                        np.array([[*(p.segment or "" for p in m.points), *[""] * (nmax - m.n)] for m in models],
                                 dtype=str),
                        {"long_name": "Body segment of the point"}),
            "model_name": ("variant", [m.name for m in models], {"long_name": "Model"}),
            "drive_point": ("variant", [m.drive_index + 1 for m in models], {"long_name": "Drive point (1-based)"}),
        },
        {
            "title": "harmonic: RMS power distribution in hand-arm-tool models",
            "force_amplitude": force,
            "force_amplitude_units": "N",
            "tool_mass": tool_mass,
            "tool_mass_units": "kg",
            "measure": "steady" if window is None else "window",
            "measure_description": ("steady state: RMS over one period of the periodic response"
                                    if window is None else
                                    f"window from rest: RMS over [0, {window:g}] s of the response started at rest"),
            "harmonic_version": __version__,
        },
    )
    if window is not None:
        ds.attrs["window"] = window
        ds.attrs["window_units"] = "s"
    return ds
