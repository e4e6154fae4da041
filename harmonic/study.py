"""Design studies: any model parameter as an axis of the result, in one vectorised call.

:func:`study` is :func:`harmonic.sweep` with parameter axes. Parameters are named
as in :meth:`harmonic.Model.parameters`:

- ``"<point>.mass"`` : body mass of a point [kg] (``"z3.mass"``),
- ``"<element>.k"``, ``"<element>.c"`` : stiffness [N/m] and damping [N s/m] of an
  element; the element id is ``"a-b"`` from its two ends (``"z2-z4.k"``,
  ``"ground-z1.c"``) unless the model file names it,
- ``"tool_mass"`` : the tool mass lumped on the drive point [kg],
- ``"force"`` : the amplitude F0 of the sine force [N].

How the values become dims (``vary={name: value}``):

- a scalar replaces the parameter and adds no dim;
- a 1-D array gets its own dim named after the parameter, with the values as
  its coordinate;
- an :class:`xarray.DataArray` keeps its dims: several DataArrays that share a
  dim vary *together* (zipped, e.g. ``dims="case"``), different dims make an
  outer grid. A DataArray with a ``variant`` dim gives per-variant values.

The result has the variables of :func:`harmonic.sweep` (``inertia``, ``loss``,
``elasticity``, ``total``, ``share``, ``displacement``, same names, long names
and units) with dims ``(variant, *parameter_dims, frequency, point)``; each
varied parameter is a coordinate named after it (``ds["z3.mass"]``).

A variant that does not have a varied parameter (``"z4.mass"`` on the 3-point
ISO model) gets NaN for all its values (its row would otherwise silently ignore
the parameter); the names are listed in the global attribute
``missing_parameters`` as ``"variant:parameter"``. A name that no variant knows is
an error.

Derivation: the per-variant kernel builds the batched parameter vectors
``masses (..., n)``, ``k (..., e)``, ``c (..., e)``, ``tool_mass (...)``,
``F0 (...)`` and applies :func:`harmonic.assemble.assemble` (eq. 3.1, 3.2),
:func:`harmonic.engine.steady.displacement` and :func:`harmonic.engine.products.steady_powers`
(eq. 4.2-4.7) or :func:`harmonic.engine.window.window_powers` to the whole batch at once;
:func:`harmonic.parallel.apply_kernel` runs it in memory or chunk by chunk on dask.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import xarray as xr

from .engine.products import KINDS, total_and_share
from .engine.steady import check_finite, engine_for, steady_batch
from .engine.window import window_powers
from .errors import HarmonicError
from .limits import check_memory
from .model import Model
from .parallel import apply_kernel, is_dask
from .studyquantities import assemble_sets as _assemble
from .sweep import PAPER_FREQUENCIES, check_frequency, resolve_variants, sweep

__all__ = ["study", "sine_only", "run_respond", "check_respond", "parameter_names", "order_parameters", "check_parameter_values", "check_vary", "run_study",
           "RESERVED_DIMS", "study_bytes", "drop_varied_attrs"]

#: Dims of the result that a parameter axis may not use.
RESERVED_DIMS = ("frequency", "point")

#: Kernel outputs, each (..., n): the three RMS powers [W] and the complex displacement [m].
_OUTPUTS = (*KINDS, "displacement")


def parameter_names(model: Model) -> tuple[str, ...]:
    """All parameter names of a model for :func:`study`: :meth:`Model.parameters` and ``"force"``.

    Examples
    --------
    >>> from harmonic import load
    >>> parameter_names(load("iso10068-z"))[:4]
    ('z1.mass', 'z2.mass', 'z3.mass', 'ground-z1.k')
    """
    return (*model.parameters(), "force")


def order_parameters(names: Iterable[str]) -> list[str]:
    """Names in a canonical order: masses, stiffnesses, dampings, ``tool_mass``, ``force``.

    Within each group the first appearance is kept; duplicates are dropped.

    Examples
    --------
    >>> order_parameters(["z1-z2.c", "tool_mass", "z1-z2.k", "z2.mass", "z1.mass", "z2.mass"])
    ['z2.mass', 'z1.mass', 'z1-z2.k', 'z1-z2.c', 'tool_mass']
    """
    names = list(dict.fromkeys(names))
    groups = (lambda s: s.endswith(".mass"), lambda s: s.endswith(".k"), lambda s: s.endswith(".c"),
              lambda s: s == "tool_mass", lambda s: s == "force")
    return [s for test in groups for s in names if test(s)]


def _rule(name: str) -> tuple[str, bool]:
    """(description, strictly positive?) of the admissible values of a parameter."""
    if name.endswith(".mass") or name == "force":
        return "> 0", True
    return ">= 0", False


def check_parameter_values(name: str, values, *, field: str = "vary") -> None:
    """Raise a one-line HarmonicError if ``values`` are not admissible for parameter ``name``.

    Masses and the force must be > 0 and finite; k, c and the tool mass >= 0 and finite.

    Examples
    --------
    >>> check_parameter_values("z1.mass", [1.0, -2.0])
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: vary['z1.mass'] must be > 0 and finite, got -2.0
    """
    arr = np.asarray(values)
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise HarmonicError(f"{field}[{name!r}] must be real numbers, got dtype {arr.dtype}")
    arr = arr.astype(float)
    rule, positive = _rule(name)
    ok = np.isfinite(arr) & ((arr > 0) if positive else (arr >= 0))
    if not ok.all():
        raise HarmonicError(f"{field}[{name!r}] must be {rule} and finite, got {float(arr[~ok].flat[0])!r}")


def _axis(name: str, value) -> xr.DataArray:
    """The values of one varied parameter as a DataArray (see the module docstring)."""
    if isinstance(value, xr.DataArray):
        da = value
        if da.size == 0:
            raise HarmonicError(f"vary[{name!r}] is empty")
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise HarmonicError(f"vary[{name!r}] must be a number, an array or a DataArray, got {value!r}") from None
        if arr.ndim == 0:
            da = xr.DataArray(arr)
        elif arr.ndim == 1 and arr.size:
            da = xr.DataArray(arr, dims=name, coords={name: arr})
        else:
            raise HarmonicError(f"vary[{name!r}] must be 1-D (or a DataArray with named dims), got shape {arr.shape}")
    for dim in da.dims:
        if dim in RESERVED_DIMS:
            raise HarmonicError(f"vary[{name!r}] uses the reserved dim {dim!r}; rename it")
    check_parameter_values(name, da.compute().values if is_dask(da) else da.values)
    return da.astype(float)


#: Bytes of results per block of parameter sets inside the kernel: bounds the working
#: memory of one call (the blocks are also the progress bar's steps).
BLOCK_BYTES = 1 << 25

#: Lanes x frequencies per block of the window measure (about 1 s of work on one core): a progress bar
#: over a long window study moves every block instead of once per variant.
WINDOW_BLOCK = 256

#: Kernel outputs: the three RMS powers [W], the shares [%] (..., points), the complex
#: displacement [m] (..., points) and the total [W] (...).
_OUTPUTS = (*KINDS, "share", "displacement", "total")

#: The complex variables of any study.
_COMPLEX = ("displacement", "impedance", "apparent_mass", "transmissibility")


def _kernel(*args, model: Model, names: tuple[str, ...], force: float, window: float | None, points: int,
            absent: int = 0, progress=None, out: dict | None = None, engine: str | None = None):
    """Powers, shares, displacement and total of one model over a batch: a tuple of 6 arrays, see ``_OUTPUTS``.

    ``args`` are the varied parameter values (in the order of ``names``), then
    ``absent`` arrays of parameters the model lacks, then the frequency [Hz]; all
    broadcast against each other, the frequency on the last axis (as
    :func:`xarray.apply_ufunc` passes them). The parameter sets (the broadcast of
    all but the last axis, G of them) are assembled (eq. 3.1, 3.2) and solved by
    :func:`harmonic.engine.steady.steady_batch` (the kernel of :func:`harmonic.sweep`,
    chosen by its cost model) or :func:`harmonic.engine.window.window_powers`, in
    blocks of about :data:`BLOCK_BYTES` of results. ``points >= model.n``: the
    points the model does not have are NaN; with ``absent > 0`` everything is NaN.
    ``progress(k)`` is called after each block with the lanes done. ``out``:
    point-major arrays to fill, ``(G, points, F)`` for the five outputs with a
    point axis and ``"total"`` (G, F) (the in-memory study writes straight into
    its Dataset's arrays). ``engine``: the steady kernel for every block (default:
    :func:`harmonic.engine.steady.engine_for` of the whole batch, chosen once, so that
    all blocks are computed alike).

    Returns arrays of shape (..., F, points) (the total (..., F)).
    """
    arrays = [np.asarray(a, dtype=float) for a in args]
    shape = np.broadcast_shapes(*(a.shape for a in arrays))
    if not shape:
        shape = (1,)
        arrays = [a.reshape(1) for a in arrays]
    pshape, F = shape[:-1], shape[-1]
    G = int(np.prod(pshape, dtype=np.int64))
    n = model.n
    # results point-major (G, points, F), presented as (..., F, points)
    if out is None:
        out = {k: np.empty((G, points, F), dtype=complex if k == "displacement" else float)
               for k in _OUTPUTS if k != "total"} | {"total": np.empty((G, F))}
    rows = {k: v for k, v in out.items() if k != "total"}
    total = out["total"]
    for v in rows.values():                  # NaN where the model has no point (or lacks a parameter)
        v[:, 0 if absent else n:] = np.nan
    if absent:
        total[...] = np.nan
    views = {k: v.transpose(0, 2, 1) for k, v in rows.items()} | {"total": total}
    if not absent and G and F:
        values, frequency = arrays[:len(names)], arrays[-1].reshape(-1)
        flat = [np.broadcast_to(v, shape)[..., 0].reshape(G) for v in values]   # constant over frequency
        m, C, K, f0 = _assemble(model, names, force, flat)
        step = max(1, BLOCK_BYTES // max(1, F * n * 64))
        if window is not None:       # the window measure costs ~ms a lane: blocks of ~1 s, the progress bar's steps
            step = min(step, max(1, WINDOW_BLOCK // max(1, F)))
        if window is None and engine is None:
            fall = np.zeros((G, n))
            fall[:, model.drive_index] = f0
            engine = engine_for(m, C, K, 2.0 * np.pi * frequency, fall)
        for lo in range(0, G, step):
            g = slice(lo, min(G, lo + step))
            out = {k: v[g, :, :n] for k, v in views.items() if k != "total"} | {"total": total[g]}
            fvec = np.zeros((g.stop - lo, n))
            fvec[:, model.drive_index] = f0[g]
            _solve_block(m[g], C[g], K[g], frequency, fvec, window, out, model, engine)
            if progress is not None:
                progress((g.stop - lo) * F)
    res = tuple(views[k].reshape(pshape + views[k].shape[1:]) for k in _OUTPUTS)
    return res


def _solve_block(m, C, K, frequency, fvec, window, out: dict, model: Model, engine: str | None = None) -> None:
    """One block of G parameter sets into ``out`` (views (g, F, n), total (g, F)); one-line errors."""
    omega = 2.0 * np.pi * frequency
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):    # checked just below
            if window is None:
                steady_batch(m, C, K, omega, fvec, out=out, engine=engine)
            else:
                p = window_powers(m[:, None], C[:, None], K[:, None], omega, fvec[:, None], window)
                out["displacement"][...] = p["displacement"]
                for k in KINDS:
                    out[k][...] = p[k]
                total_and_share(out, out)
    except np.linalg.LinAlgError:
        raise HarmonicError(f"{model.id or model.name!r}: the dynamic stiffness is singular at one of the "
                            "frequencies (an undamped resonance): the response is not finite") from None
    check_finite(m, C, K, frequency, fvec, out, name=model.id or model.name)


def run_study(models: Sequence[Model], values: Sequence[Mapping[str, xr.DataArray]], frequency: np.ndarray, *,
              force: float, tool_mass: float, window: float | None, chunks=None,
              missing: Mapping[str, xr.DataArray] | None = None, progress=None,
              quantities: Sequence[str] = ("powers",), acceleration: float | None = None,
              general: bool = False) -> xr.Dataset:
    """The study Dataset for models with per-model parameter values (the engine of :func:`study`).

    Parameters
    ----------
    models : sequence of Model
        The variants (their tool mass already set).
    values : sequence of mapping of str to DataArray
        For each model, the varied parameters it has (names of :func:`parameter_names`).
    frequency : ndarray, shape (F,)
        Checked frequencies [Hz].
    force, tool_mass, window : keyword-only
        The base force [N], tool mass [kg] (for the attrs) and measure (None or T [s]).
    chunks : keyword-only
        See :func:`harmonic.parallel.apply_kernel`.
    missing : mapping of str to DataArray, keyword-only
        ``"variant:parameter"`` -> that parameter's values: the variant lacks it and
        gets NaN along the parameter's dims.
    progress : callable, keyword-only
        Called as ``progress(k)`` with the number of points (parameter set x
        frequency) done, after each block of work (in memory; with dask, the
        chunks' progress is the caller's).
    quantities : sequence of str, keyword-only
        Names of :data:`harmonic.studyquantities.QUANTITIES`; anything but the paper's
        ``("powers",)`` goes through :func:`harmonic.studyquantities.quantity_kernel`
        (steady state, sine), which also takes a prescribed peak ``acceleration``
        [m/s^2] itself (the powers-only path is rescaled by the caller; ``general=True``
        sends the powers through that kernel too).

    Returns
    -------
    xarray.Dataset
        dims ``(variant, *parameter_dims, frequency, point)``; see the module docstring.

    Raises
    ------
    HarmonicError
        A non-finite response at some frequency (an undamped resonance, or a
        frequency too high for double precision), naming the variant and the
        frequency; the result would not fit in memory (:func:`harmonic.limits.check_memory`).
    """
    missing = dict(missing or {})
    if tuple(quantities) != ("powers",) or general:
        return _run_quantities(models, values, frequency, force=force, acceleration=acceleration,
                               tool_mass=tool_mass, chunks=chunks, missing=missing, progress=progress,
                               quantities=tuple(quantities))
    meta = _meta(models, frequency, force=force, tool_mass=tool_mass, window=window)
    nmax = meta.sizes["point"]
    freq = xr.DataArray(frequency, dims="frequency")
    pdims, sizes = _parameter_dims(values, missing), _sizes(values, missing)
    lazy = chunks is not None or any(is_dask(v) for vals in values for v in vals.values())
    if not lazy:
        check_memory(study_bytes(len(models), sizes, frequency.size, nmax),
                     what=f"the study ({_describe(len(models), sizes, frequency.size, nmax)})",
                     hint="ask for fewer values or frequencies, or run it in chunks on dask (chunks=, --workers)")
    if not lazy:
        q = _in_memory(models, values, missing, freq, pdims, sizes, nmax, force=force, window=window,
                       progress=progress)
    else:
        q = _on_dask(models, values, missing, freq, pdims, sizes, nmax, force=force, window=window, chunks=chunks)
    data = {}
    for name in ("inertia", "loss", "elasticity", "total", "share", "displacement"):
        data[name] = q[name].assign_attrs(meta[name].attrs)
    ds = xr.Dataset(data)
    ds = ds.assign_coords({name: meta[name] for name in ("variant", "point", "point_name", "point_id", "point_segment",
                                                         "model_name", "drive_point")})
    ds = ds.assign_coords(frequency=("frequency", frequency, meta.frequency.attrs))
    ds.attrs = dict(meta.attrs, kind="study")
    ds.attrs["missing_parameters"] = ", ".join(missing)
    return ds


def _run_quantities(models, values, frequency, *, force, acceleration, tool_mass, chunks, missing, progress,
                    quantities) -> xr.Dataset:
    """The study Dataset of any quantities under a sine (:mod:`harmonic.studyquantities`), in memory or on dask."""
    from .responses import responses
    from .studyquantities import CORE, POWERS, RESPOND_ATTRS, excitation_attrs, quantity_kernel, variables_of

    variables = variables_of(quantities)
    meta = responses(list(models), frequency[:1], force=1.0)      # the coords and attrs of the one data contract
    if "powers" in quantities:
        powers = _meta(models, frequency, force=1.0, tool_mass=tool_mass, window=None)
    core_sizes = {d: meta.sizes[d] for d in ("point", "element", "segment")}
    freq = xr.DataArray(frequency, dims="frequency")
    pdims, sizes = _parameter_dims(values, missing), _sizes(values, missing)
    lazy = chunks is not None or any(is_dask(v) for vals in values for v in vals.values())
    width = sum((16 if v in _COMPLEX else 8) * (core_sizes[CORE[v]] if CORE[v] else 1) for v in variables)
    if not lazy:
        V, F = len(models), frequency.size
        check_memory(2.0 * V * math.prod(sizes.values()) * F * width,
                     what=f"the study ({_describe(V, sizes, F, core_sizes['point'])})",
                     hint="ask for fewer values or frequencies, or run it in chunks on dask (chunks=, --workers)")
    kwargs = {"force": force, "acceleration": acceleration, "variables": variables, "sizes": core_sizes}
    if lazy:
        q = _on_dask(models, values, missing, freq, pdims, sizes, core_sizes, force=force, window=None,
                     chunks=chunks, kernel=quantity_kernel, outputs=variables, core=CORE, kwargs=kwargs)
    else:
        pshape = tuple(sizes[d] for d in pdims)
        G = math.prod(pshape)
        arrs = {v: np.empty((V, G, F, *((core_sizes[CORE[v]],) if CORE[v] else ())),
                            dtype=complex if v in _COMPLEX else float) for v in variables}
        template = xr.DataArray(np.empty(pshape, dtype=bool), dims=pdims) if pdims else None
        for i, (model, vals) in enumerate(zip(models, values)):
            names, inputs, absent = _model_inputs(model, vals, missing)
            arrays = [(xr.broadcast(da, template)[0].transpose(*pdims).values if template is not None
                       else da.values)[..., None] for da in inputs]
            quantity_kernel(*arrays, frequency.reshape((1,) * len(pdims) + (F,)), model=model, names=names,
                            absent=absent, progress=progress, out={v: a[i] for v, a in arrs.items()}, **kwargs)
        q = {v: xr.DataArray(a.reshape((V, *pshape, *a.shape[2:])),
                             dims=("variant", *pdims, "frequency", *((CORE[v],) if CORE[v] else ())))
             for v, a in arrs.items()}
    data = {}
    for v in variables:
        attrs = powers[v].attrs if v in POWERS else RESPOND_ATTRS[v] if v in RESPOND_ATTRS else meta[v].attrs
        data[v] = q[v].assign_attrs(attrs)
    ds = xr.Dataset(data)
    dims = set(ds.dims)
    coords = {c: meta[c] for c in meta.coords if c != "frequency" and set(meta[c].dims) <= dims}
    ds = ds.assign_coords(coords).assign_coords(frequency=("frequency", frequency, meta.frequency.attrs))
    attrs = {k: v for k, v in meta.attrs.items() if not k.startswith(("force_amplitude", "acceleration"))}
    attrs.update(kind="study", title="harmonic: design study (biodynamic quantities over parameter axes)",
                 quantities=", ".join(quantities), missing_parameters=", ".join(missing))
    attrs.update(excitation_attrs(force if acceleration is None else None, acceleration))
    ds.attrs = attrs
    return ds


def _model_inputs(model: Model, vals, missing):
    """The kernel's inputs of one model: its varied values and the absent parameters' values (DataArrays)."""
    vid = model.id or model.name
    absent = [da.drop_vars(list(da.coords)) for key, da in missing.items() if key.split(":", 1)[0] == vid]
    return tuple(vals), [*vals.values(), *absent], len(absent)


def _in_memory(models, values, missing, freq, pdims, sizes, nmax, *, force, window, progress) -> dict:
    """The study's arrays computed in place: point-major (V, G, points, F) blocks presented as DataArrays."""
    V, F = len(models), freq.size
    pshape = tuple(sizes[d] for d in pdims)
    G = math.prod(pshape)
    rows = {k: np.empty((V, G, nmax, F), dtype=complex if k == "displacement" else float)
            for k in _OUTPUTS if k != "total"}
    total = np.empty((V, G, F))
    template = xr.DataArray(np.empty(pshape, dtype=bool), dims=pdims) if pdims else None
    for v, (model, vals) in enumerate(zip(models, values)):
        names, inputs, absent = _model_inputs(model, vals, missing)
        arrays = [(xr.broadcast(da, template)[0].transpose(*pdims).values if template is not None else da.values)
                  [..., None] for da in inputs]
        _kernel(*arrays, freq.values.reshape((1,) * len(pdims) + (F,)), model=model, names=names, force=force,
                window=window, points=nmax, absent=absent, progress=progress,
                out={k: r[v] for k, r in rows.items()} | {"total": total[v]})
    dims = ("variant", *pdims, "frequency", "point")
    q = {k: xr.DataArray(r.reshape((V, *pshape, nmax, F)).swapaxes(-1, -2), dims=dims) for k, r in rows.items()}
    q["total"] = xr.DataArray(total.reshape((V, *pshape, F)), dims=dims[:-1])
    return q


def _on_dask(models, values, missing, freq, pdims, sizes, nmax, *, force, window, chunks, kernel=None,
             outputs=_OUTPUTS, core=None, kwargs=None) -> dict:
    """The study's arrays as lazy dask-backed DataArrays (the kernel per chunk, :func:`apply_kernel`).

    The paper's powers by default; ``kernel``, ``outputs`` (names), ``core`` (name -> trailing dim
    or None, with ``nmax`` then a mapping of the trailing sizes) and ``kwargs`` for another kernel.
    """
    if kernel is None:
        kernel, core, sizes_core = _kernel, {k: "point" for k in _OUTPUTS if k != "total"} | {"total": None}, \
            {"point": nmax}
        kwargs = {"force": force, "window": window, "points": nmax}
    else:                                   # only the trailing dims the outputs have (dask wants no others)
        sizes_core = {d: nmax[d] for d in dict.fromkeys(core[k] for k in outputs) if d}
    outs = []
    for model, vals in zip(models, values):
        names, inputs, absent = _model_inputs(model, vals, missing)
        res = apply_kernel(kernel, [*inputs, freq], core_sizes=sizes_core,
                           dtype=[complex if name in _COMPLEX else float for name in outputs],
                           kwargs={"model": model, "names": names, "absent": absent, **kwargs},
                           chunks=chunks, core_dims=[[core[k]] if core[k] else [] for k in outputs])
        res = xr.Dataset(dict(zip(outputs, res)))
        res = res.drop_vars([c for c in res.coords if c not in res.dims], errors="ignore")
        extra = {d: sizes[d] for d in pdims if d not in res.dims}
        if extra:                           # a dim this model does not depend on (its values repeat)
            res = xr.Dataset({k: v.expand_dims(extra) for k, v in res.data_vars.items()})
        outs.append(res)
    if len(outs) == 1:
        q = outs[0].expand_dims("variant")
    else:
        q = xr.concat(outs, dim="variant", coords="minimal", compat="override", join="exact")
    return {name: q[name].transpose("variant", *pdims, "frequency", *((core[name],) if core[name] else ()))
            for name in outputs}


def _parameter_dims(values, missing) -> list[str]:
    """The parameter dims of a study, in order of first appearance."""
    das = [da for vals in values for da in vals.values()] + list(missing.values())
    return list(dict.fromkeys(d for da in das for d in da.dims if d != "variant"))


def _sizes(values, missing) -> dict:
    das = [da for vals in values for da in vals.values()] + list(missing.values())
    return {d: n for da in das for d, n in da.sizes.items() if d != "variant"}


#: Bytes per result point (parameter set x frequency x point): inertia, loss, elasticity,
#: share (8 each), the complex displacement (16), the total (8 per point of reduction at most),
#: and the same again for the Dataset's concatenation over the variants.
POINT_BYTES = 2 * (4 * 8 + 16 + 8)


def study_bytes(variants: int, pdims, frequencies: int, points: int, sizes: Mapping[str, int] | None = None) -> float:
    """Estimated peak bytes of an in-memory study result (see :data:`POINT_BYTES`).

    ``pdims`` is a mapping {dim: size} (or a list of dims with ``sizes``).

    Examples
    --------
    >>> study_bytes(5, {"tool_mass": 100_000}, 10_000, 4) > 1e12
    True
    """
    sizes = dict(pdims) if isinstance(pdims, Mapping) else {d: sizes[d] for d in pdims}
    return float(variants) * math.prod(sizes.values()) * frequencies * points * POINT_BYTES


def _describe(variants: int, pdims, frequencies: int, points: int) -> str:
    parts = [f"{variants} variants"] + [f"{n} {d}" for d, n in (pdims.items() if isinstance(pdims, Mapping)
                                                                else [])]
    return " x ".join(parts + [f"{frequencies} frequencies", f"{points} points"])


def _meta(models: Sequence[Model], frequency: np.ndarray, *, force: float, tool_mass: float,
          window: float | None) -> xr.Dataset:
    """The sweep's coordinates and attrs for these models (computed at the first frequency, not checked)."""
    return sweep(list(models), frequency[:1], force=force, tool_mass=tool_mass, window=window)


def _resolve(variants, tool_mass: float) -> list[Model]:
    return resolve_variants(variants, tool_mass=tool_mass)


def _scalar(value, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise HarmonicError(f"{name} must be a number, got {value!r}") from None
    check_parameter_values(name, x, field="study")
    return x


def study(variants="all", frequency: Iterable[float] | float = PAPER_FREQUENCIES, *,
          vary: Mapping[str, object] | None = None, window: float | None = None, force: float | None = None,
          tool_mass: float = 6.0, chunks=None, progress=None, acceleration: float | None = None,
          quantity: str | Sequence[str] = "powers", excitation=None) -> xr.Dataset:
    """Any biodynamic quantity over frequency, variants and any number of parameter axes, in one call.

    Parameters
    ----------
    variants : "all", str, path, Model or list of them
        As in :func:`harmonic.sweep` (``"all"``: the paper's five systems).
    frequency : float or sequence of float
        Excitation frequencies [Hz], each > 0.
    vary : mapping of str to scalar, 1-D array or xarray.DataArray, keyword-only
        Parameter values by name (``"z3.mass"``, ``"z2-z4.k"``, ``"ground-z1.c"``,
        ``"tool_mass"``, ``"force"``); see the module docstring for how values
        become dims. Masses and the force must be > 0, k, c and the tool mass >= 0,
        all finite.
    window : float or None, keyword-only
        None: steady state; T [s]: RMS over [0, T] from rest (the paper: 300 s).
    force : float or None, keyword-only
        F0 [N] where ``"force"`` is not varied; None: 200 N unless ``acceleration``.
    tool_mass : float, keyword-only
        Tool mass [kg] where ``"tool_mass"`` is not varied.
    chunks : None, int, "auto" or mapping {dim: size}, keyword-only
        Run chunk by chunk on dask (also automatic when a value is dask-backed);
        the result is then lazy: call ``.compute()`` (on a ``distributed.Client``
        to use a cluster). Needs the ``dask`` extra.
    progress : callable, keyword-only
        A progress-bar hook, called as ``progress(k)`` after each block of work
        with ``k`` the points just done (parameter sets x frequencies); the ``k``
        sum to the study's points (``tqdm(total=...).update`` fits). In-process
        runs only: chunked (dask) runs report per chunk through the caller.
    acceleration : float or None, keyword-only
        Prescribed peak acceleration amplitude of the drive point [m/s^2] instead of
        ``force`` (and of a varied ``"force"``): the force amplitude at each
        frequency and parameter value is ``A / |w^2 H_d|``, the variable
        ``force_amplitude`` [N]; every power scales with its square
        (:func:`harmonic.sweep.at_acceleration`).
    quantity : str or list of str, keyword-only
        What to compute (:data:`harmonic.studyquantities.QUANTITIES`): ``"powers"``
        (the paper's RMS powers, the default), ``"input_power"``, ``"absorbed"``
        (per element and per segment), ``"a_hw"``, ``"a_rms"``, ``"impedance"``,
        ``"apparent_mass"``, ``"transmissibility"``, or a list of them; the
        variables have the names, long names and units of :func:`harmonic.responses`
        and :func:`harmonic.respond` (plus ``force_amplitude``).
    excitation : Sine, Periodic, PulseTrain, RandomBands or None, keyword-only
        The excitation of :mod:`harmonic.excitation` instead of ``force`` /
        ``acceleration`` and ``frequency``: a :class:`~harmonic.excitation.Sine`
        (peak or rms, force or acceleration; its frequency, one value or an array,
        is the ``frequency`` dim) is solved batched; the other excitations go
        through :func:`harmonic.respond` (``frequency``: the fundamental), for the
        quantities it defines (:data:`harmonic.studyquantities.RESPOND_QUANTITIES`).

    Returns
    -------
    xarray.Dataset
        Variables of the quantities (by default those of :func:`harmonic.sweep`) with dims
        ``(variant, *parameter_dims, frequency, point)`` (``total``: no ``point``);
        coordinates: those of the sweep and one per varied parameter; attrs of the
        sweep plus ``varied_parameters`` and ``missing_parameters``.

    Raises
    ------
    HarmonicError
        Unknown parameter name, inadmissible value, reserved dim name, a stiffness
        set to 0 that leaves a point not tied to ground (one line; see :func:`check_vary`).

    Examples
    --------
    Total power at 16 Hz for three tool masses, steady state:

    >>> ds = study("iso10068-z", [16.0], vary={"tool_mass": [2.0, 6.0, 12.0]})
    >>> ds.total.dims
    ('variant', 'tool_mass', 'frequency')
    >>> ds.total.sel(variant="iso10068-z", frequency=16.0).values.round(1)
    array([441.2, 112.9,  38.7])

    Two stiffnesses varied together along one dim (zip) against a grid of forces:

    >>> import xarray as xr
    >>> case = {"z2-z4.k": xr.DataArray([3e4, 4e4], dims="case"),
    ...         "z3-z4.k": xr.DataArray([5e4, 6e4], dims="case"), "force": [100.0, 200.0]}
    >>> study("dong2007-v2", [30.0], vary=case).total.shape
    (1, 2, 2, 1)

    Power absorbed per body segment and the Wh-weighted acceleration under a sine of
    10 m/s^2 rms prescribed at the handle, over the tool mass: with the handle's motion
    prescribed the body's response does not depend on the tool mass, only the force
    needed does:

    >>> from harmonic.excitation import Sine
    >>> ds = study("dong2007-v2", vary={"tool_mass": [2.0, 6.0]}, quantity=["absorbed", "a_hw"],
    ...            excitation=Sine(40.0, rms=10.0, quantity="acceleration"))
    >>> ds.absorbed_segment.dims
    ('variant', 'tool_mass', 'frequency', 'segment')
    >>> ds.absorbed_segment.sel(segment="hand-tool").round(4).values.ravel().tolist()
    [0.1776, 0.1776]
    >>> ds.a_hw.round(3).values.ravel().tolist(), ds.force_amplitude.round(0).values.ravel().tolist()
    ([4.091, 4.091], [30.0, 85.0])
    """
    from .studyquantities import check_quantity
    from .sweep import DEFAULT_FORCE, at_acceleration

    quantities = check_quantity(quantity)
    if excitation is not None:
        got = _from_excitation(excitation, frequency, force, acceleration, vary)
        if got is None:
            return _respond_study(variants, excitation, vary=vary, window=window, tool_mass=tool_mass,
                                  quantities=quantities, progress=progress, chunks=chunks)
        frequency, force, acceleration = got
    f = check_frequency(frequency)
    if acceleration is not None:
        from .sweep import excitation as check_excitation

        acceleration = check_excitation(force, acceleration)[1]     # not with force; > 0 and finite
        if "force" in (vary or {}):
            raise HarmonicError("vary: 'force' cannot be varied with a prescribed acceleration")
    force = _scalar(1.0 if acceleration is not None else DEFAULT_FORCE if force is None else force,
                    "force")                                  # a unit force is rescaled at the end
    tool_mass = _scalar(tool_mass, "tool_mass")
    if window is not None:
        try:
            window = float(window)
        except (TypeError, ValueError):
            raise HarmonicError(f"window must be a number of seconds, got {window!r}") from None
        if not (math.isfinite(window) and window > 0):
            raise HarmonicError(f"window must be > 0 and finite, got {window!r}")
    if window is not None and quantities != ("powers",):
        from .excitation import Sine

        return _respond_study(variants, Sine(f, force if acceleration is None else acceleration,
                                             "force" if acceleration is None else "acceleration"),
                              vary=vary, window=window, tool_mass=tool_mass, quantities=quantities,
                              progress=progress, chunks=chunks)
    models = _resolve(variants, tool_mass)
    axes, per_model, missing = check_vary(models, vary)
    # a prescribed acceleration on a study where some variant lacks a parameter (NaN rows) or of other
    # quantities: the force per frequency inside the kernel; otherwise unit-force powers rescaled
    general = acceleration is not None and bool(missing) and window is None
    rescale = acceleration is not None and quantities == ("powers",) and not general
    ds = run_study(models, per_model, f, force=force, tool_mass=tool_mass, window=window, chunks=chunks,
                   missing=missing, progress=progress, quantities=quantities,
                   acceleration=None if rescale else acceleration, general=general)
    ds = _label_axes(ds, axes)
    return at_acceleration(ds, acceleration) if rescale else ds


def _label_axes(ds: xr.Dataset, axes: Mapping[str, xr.DataArray]) -> xr.Dataset:
    """``ds`` with a coordinate per varied parameter (long name, units), ``varied_parameters``, scalar attrs dropped."""
    coords = {}
    for name, da in axes.items():
        if "variant" in da.dims:
            da = da.sel(variant=ds.variant.values)
        coords[name] = da.variable.copy(deep=False)
        coords[name].attrs = {"long_name": f"Parameter {name}", "units": _units(name)}
        coords.update({c: da.coords[c] for c in da.coords if c != name and c not in ds.coords})
    ds = ds.assign_coords(coords)
    ds.attrs["varied_parameters"] = ", ".join(axes)
    drop_varied_attrs(ds, axes)
    return ds


def sine_only(excitation, frequency, force, acceleration, *, who: str):
    """``(frequency, force, acceleration)`` of a :class:`Sine` excitation for ``who``, which takes only a sine."""
    got = _from_excitation(excitation, frequency, force, acceleration, {})
    if got is None:
        raise HarmonicError(f"excitation: {who} takes a Sine only, got {type(excitation).__name__}")
    return got


def _from_excitation(excitation, frequency, force, acceleration, vary):
    """``(frequency, force, acceleration)`` of a :class:`Sine` excitation; None for the other kinds (respond)."""
    from .excitation import Sine

    if force is not None or acceleration is not None:
        raise HarmonicError("excitation: give the amplitude in the excitation, not force or acceleration too")
    if frequency is not PAPER_FREQUENCIES:
        raise HarmonicError("excitation: its frequency is the study's; do not give frequency too")
    if not isinstance(excitation, Sine):
        return None
    if "force" in (vary or {}):
        raise HarmonicError("vary: 'force' cannot be varied with an excitation (vary its amplitude instead)")
    if isinstance(excitation.peak, tuple):
        raise HarmonicError("excitation: a Sine with an array amplitude is not a study axis; vary 'force' instead")
    f = np.atleast_1d(np.asarray(excitation.frequency, dtype=float))
    peak = float(excitation.peak)
    return (f, peak, None) if excitation.quantity == "force" else (f, None, peak)


#: Global attrs of a sweep that a varied parameter makes meaningless: parameter -> attrs.
_SCALAR_ATTRS = {"tool_mass": ("tool_mass", "tool_mass_units"), "force": ("force_amplitude", "force_amplitude_units")}


def drop_varied_attrs(ds: xr.Dataset, varied) -> None:
    """Remove the scalar attrs (``tool_mass``, ``force_amplitude``) of parameters that are varied, in place.

    Their values are in the coordinate of the same name; a single number in the
    attrs would be wrong for all but one of them.
    """
    for name in varied:
        for key in _SCALAR_ATTRS.get(name, ()):
            ds.attrs.pop(key, None)


def check_vary(models: Sequence[Model], vary: Mapping[str, object] | None):
    """Check the ``vary`` of :func:`study` against the models; split it per model.

    Checks the names (each known to some model), the values (:func:`check_parameter_values`,
    dims) and that every point of every model stays tied to ground through springs
    (k > 0) for each combination of varied stiffnesses that occurs (the rule of the
    model loader, :class:`harmonic.Model`): a stiffness may be 0 as long as the
    other springs still ground every point.

    Parameters
    ----------
    models : sequence of Model
        The variants (resolved, their tool mass set).
    vary : mapping of str to scalar, 1-D array or DataArray, or None
        As in :func:`study`.

    Returns
    -------
    axes : dict of str to DataArray
        The values of each varied parameter.
    per_model : list of dict of str to DataArray
        For each model, the varied parameters it has (a ``variant`` dim selected away).
    missing : dict of str to DataArray
        ``"variant:parameter"`` -> values, for the parameters a variant lacks.

    Raises
    ------
    HarmonicError
        Unknown name, inadmissible value, or a value that leaves a point floating (one line).

    Examples
    --------
    >>> from harmonic import load
    >>> check_vary([load("dong2007-v2")], {"ground-z1.k": [0.0, 1e4]})
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: vary: 'ground-z1.k' = 0.0 leaves points z1, z2, z3, z4 of 'dong2007-v2' not tied ...
    """
    vary = dict(vary or {})
    if not all(isinstance(k, str) for k in vary):
        raise HarmonicError(f"vary must map parameter names to values, got {vary!r}")
    known = {name for model in models for name in parameter_names(model)}
    for name in vary:
        if name not in known:
            raise HarmonicError(f"vary: unknown parameter {name!r}; known: "
                                f"{', '.join(sorted(known))}")
    axes = {name: _axis(name, value) for name, value in vary.items()}
    per_model, missing = [], {}
    for model in models:
        vid = model.id or model.name
        own = set(parameter_names(model))
        vals = {}
        for name, da in axes.items():
            if "variant" in da.dims:
                if "variant" not in da.coords or vid not in da["variant"].values:
                    raise HarmonicError(f"vary[{name!r}] has a variant dim without the variant {vid!r}")
                da = da.sel(variant=vid, drop=True)
            if name in own:
                vals[name] = da
            else:
                missing[f"{vid}:{name}"] = da
        _check_grounded(model, vals)
        per_model.append(vals)
    return axes, per_model, missing


def _check_grounded(model: Model, vals: Mapping[str, xr.DataArray]) -> None:
    """Raise if some combination of the varied stiffnesses ``vals`` leaves a point of ``model`` floating.

    Only whether each k is 0 matters, so each distinct zero pattern that occurs is
    checked once by rebuilding the model (:meth:`Model.with_parameters`), whose
    constructor applies the loader's grounding rule.
    """
    from .errors import ModelError

    zeros = {name: (da.compute() if is_dask(da) else da) == 0 for name, da in vals.items() if name.endswith(".k")}
    zeros = {name: z for name, z in zeros.items() if bool(z.any())}
    if not zeros:
        return          # every varied k > 0: at least the springs of the (grounded) model itself
    names = list(zeros)
    stacked = np.stack([z.values.ravel() for z in xr.broadcast(*zeros.values())], axis=-1)
    for pattern in np.unique(stacked, axis=0):
        if not pattern.any():
            continue
        # zero where the pattern says so, a positive stand-in elsewhere (only k > 0 vs k == 0 matters)
        trial = {name: 0.0 if zero else 1.0 for name, zero in zip(names, pattern)}
        try:
            model.with_parameters(**trial)
        except ModelError as e:
            what = " with ".join(f"{name!r} = 0.0" for name, zero in zip(names, pattern) if zero)
            loose = str(e).split(" are not tied", 1)[0].removeprefix("points ")
            raise HarmonicError(f"vary: {what} leaves points {loose} of {model.id or model.name!r} not tied to "
                                "ground through springs (k > 0): the model would have a free rigid-body "
                                "motion") from None


def _units(name: str) -> str:
    """SI unit of a parameter by its name."""
    if name.endswith(".mass") or name == "tool_mass":
        return "kg"
    if name.endswith(".k"):
        return "N/m"
    if name.endswith(".c"):
        return "N s/m"
    return "N"


#: quantity -> the variables of :func:`harmonic.respond` it takes (with ``force_rms``, always).
_RESPOND_VARIABLES = {"powers": ("inertia", "loss", "elasticity", "share", "total"), "input_power": ("input_power",),
                      "absorbed": ("absorbed", "absorbed_segment"), "a_hw": ("a_hw",), "a_rms": ("a_rms",)}


def _respond_study(variants, excitation, *, vary, window, tool_mass, quantities, progress, chunks) -> xr.Dataset:
    """A study under any excitation of :func:`harmonic.respond`: every parameter set a model of one respond call.

    Each variant's parameter sets become models (:meth:`Model.with_parameters`) that one
    :func:`harmonic.respond` call computes (pulse trains of a force and windows from rest
    batched over the models by its exact engine); the results take the parameter dims.
    """
    check_respond(excitation, quantities, window=window, chunks=chunks, varied=vary or {})
    tool_mass = _scalar(tool_mass, "tool_mass")
    models = _resolve(variants, tool_mass)
    axes, per_model, missing = check_vary(models, vary)
    ds = run_respond(models, per_model, excitation, window=window, quantities=quantities, missing=missing,
                     progress=progress)
    return _label_axes(ds, axes)


def check_respond(excitation, quantities: Sequence[str], *, window, chunks, varied) -> None:
    """Refuse in one line what a study through :func:`harmonic.respond` does not offer (quantities, chunks, axes)."""
    from .excitation import expand
    from .studyquantities import RESPOND_QUANTITIES

    bad = [q for q in quantities if q not in RESPOND_QUANTITIES]
    if bad:
        raise HarmonicError(f"quantity {bad[0]!r} is a function of frequency under a sine (steady state); under "
                            f"{type(excitation).__name__}{' or a window' if window is not None else ''} give one "
                            f"of {', '.join(RESPOND_QUANTITIES)}")
    if chunks is not None:
        raise HarmonicError("chunks: a study under a periodic, pulse or random excitation (or a window) runs in "
                            "memory only")
    from .excitation import Sine

    items = expand(excitation)[0]
    sines = isinstance(excitation, Sine)
    if len(items) > 1 and not (sines and len({e.frequency for e in items}) == len(items)):
        raise HarmonicError("excitation: an array parameter of the excitation is not a study axis here; give "
                            "one excitation (vary the model parameters)")
    if "force" in varied:
        raise HarmonicError("vary: 'force' cannot be varied with an excitation (vary its amplitude instead)")


def run_respond(models: Sequence[Model], values: Sequence[Mapping[str, xr.DataArray]], excitation, *,
                window: float | None, quantities: Sequence[str], missing: Mapping[str, xr.DataArray] | None = None,
                progress=None) -> xr.Dataset:
    """The study Dataset under an excitation of :func:`harmonic.respond` (the engine of :func:`_respond_study`).

    ``models``, ``values`` and ``missing`` as in :func:`run_study`; one respond call per
    variant over the models of its parameter sets. Dims ``(variant, *parameter_dims,
    frequency, ...)``; ``frequency`` the fundamental (a sine over frequencies: its frequencies).
    """
    from .excitation import Sine, expand
    from .respond import respond

    missing = dict(missing or {})
    per_model = values
    items = expand(excitation)[0]
    sines = isinstance(excitation, Sine)             # a sine over frequencies: the excitations make the frequency dim
    base = respond(models, excitation, window=window)          # the coords and attrs (and the unvaried results)
    variables = (*dict.fromkeys(v for q in quantities for v in _RESPOND_VARIABLES[q]), "force_rms")
    pdims, sizes = _parameter_dims(per_model, missing), _sizes(per_model, missing)
    pshape = tuple(sizes[d] for d in pdims)
    G = math.prod(pshape)
    template = xr.DataArray(np.empty(pshape, dtype=bool), dims=pdims) if pdims else None
    parts = []
    for model, vals in zip(models, per_model):
        vid = model.id or model.name
        lacks = any(key.split(":", 1)[0] == vid for key in missing)
        flat = {name: (xr.broadcast(da, template)[0].transpose(*pdims).values if template is not None
                       else da.values).reshape(-1) for name, da in vals.items()}
        if lacks:
            one = base.sel(variant=[vid])[list(variables)]
            parts.append(xr.full_like(one.isel(variant=[0] * G), np.nan))
        elif flat:
            sets = [dataclasses.replace(model.with_parameters(**{k: float(v[g]) for k, v in flat.items()}),
                                        id=f"{vid}#{g}") for g in range(G)]
            parts.append(respond(sets, excitation, window=window)[list(variables)])   # one batch per variant
        else:
            parts.append(base.sel(variant=[vid])[list(variables)].isel(variant=[0] * G))
        if progress is not None:
            progress(G)
    out = {}
    def per_frequency(da):                          # (G, frequency, *core): the excitations of a sine are frequencies
        if not sines:
            return da.isel(excitation=0)
        return da.isel(frequency=0, drop=True).rename(excitation="frequency")

    for v in variables:
        stacked = np.stack([per_frequency(p[v]).values for p in parts])         # (V, G, frequency, *core)
        core = [d for d in base[v].dims if d not in ("variant", "excitation")]
        out[v] = xr.DataArray(stacked.reshape((len(models), *pshape, *stacked.shape[2:])),
                              dims=("variant", *pdims, *core), attrs=base[v].attrs)
    ds = xr.Dataset(out)
    dims = set(ds.dims)
    ds = ds.assign_coords({c: base[c] for c in base.coords if set(base[c].dims) <= dims - {"frequency"}
                           and c != "excitation"})
    if sines:
        ds = ds.assign_coords(frequency=("frequency", [e.frequency for e in items], base.frequency.attrs))
    else:
        ds = ds.assign_coords(frequency=base.frequency)
        ds = ds.assign_coords({c: base[c].isel(excitation=0, drop=True) for c in base.coords
                               if base[c].dims == ("excitation",) and c not in ("excitation", "quantity")})
    ds.attrs = dict(base.attrs, kind="study", quantities=", ".join(quantities), missing_parameters=", ".join(missing),
                    excitation=str(base.quantity.values[0]))
    return ds
