"""Frequency sweeps over model variants: the only place arrays become a Dataset.

:func:`sweep` returns the Dataset of the sweep's data contract:
dims ``variant``, ``frequency`` [Hz] and ``point`` (1-based), data variables
``inertia``, ``loss``, ``elasticity`` [W] (RMS power at each point),
``total`` [W] (their sum over the points), ``share`` [%] (eq. 4.9) and
``displacement`` [m] (complex amplitude, ``z(t) = Im(Z e^{i 2 pi f t})``), with
the coordinates ``point_name``, ``point_id``, ``point_segment`` (the body segment
of the point), ``model_name`` and ``drive_point``, and the attrs of the data
contract (:mod:`harmonic.contract`: ``kind = "sweep"``, ``tool_mass``,
``excitation_description``).
"""

from __future__ import annotations

import math
import os
import threading
from collections import OrderedDict
from collections.abc import Iterable, Sequence

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._version import __version__
from .assemble import assemble
from .catalog import DEFAULT_TOOL_MASS, PAPER, load
from .catalog import names as catalog_names
from .contract import acceleration_description, force_description
from .errors import HarmonicError
from .finite import check_result
from .limits import check_memory
from .model import Model
from .engine.products import KINDS, total_and_share
from .engine.steady import all_clean, check_finite, steady_response, steady_response_many
from .engine.window import window_powers

if TYPE_CHECKING:                 # xarray is imported by the functions that build or take a Dataset
    import xarray as xr

__all__ = ["sweep", "sweep_arrays", "SweepArrays", "check_sweep", "SWEEP_VARIABLES", "resolve_variants", "check_frequency", "check_size",
           "sweep_bytes", "PAPER_FREQUENCIES", "model_arrays", "dataset", "excitation", "at_acceleration",
           "DEFAULT_FORCE", "force_description", "acceleration_description"]

#: The four excitation frequencies of the paper's study [Hz] (section 4).
PAPER_FREQUENCIES = (16.0, 30.0, 60.0, 90.0)

_LONG = {
    "inertia": "RMS power of inertia",
    "loss": "RMS power of loss",
    "elasticity": "RMS power of elasticity",
}


def resolve_variants(variants, *, tool_mass: float | None = None) -> list[Model]:
    """Models for ``"all"`` (the paper's five systems), ``"catalog"`` (every catalog model), a name, a path, a Model, or a list of them.

    A comma-separated string is split. ``tool_mass`` [kg] is put on every model;
    None keeps a Model's own tool mass and gives catalog models and model files
    the paper's 6 kg. Raises :class:`HarmonicError` naming an unknown variant.

    Examples
    --------
    >>> [m.tool_mass for m in resolve_variants(["iso10068-z", load("iso10068-x", tool_mass=0.5)])]
    [6.0, 0.5]
    """
    if tool_mass is not None:
        tool_mass = _check_scalar(tool_mass, "tool_mass", allow_zero=True)
    if isinstance(variants, (str, os.PathLike, Model)):
        items: Sequence = [variants]
        if isinstance(variants, str):
            items = [v.strip() for v in variants.split(",") if v.strip()]
    else:
        try:
            items = list(variants)
        except TypeError:
            raise HarmonicError(f"variants must be 'all', a name, a path, a Model or a list of them, "
                                f"got {type(variants).__name__}") from None
    mass = DEFAULT_TOOL_MASS if tool_mass is None else tool_mass
    out: list[Model] = []
    for item in items:
        if isinstance(item, str) and item == "all":
            out.extend(load(name, tool_mass=mass) for name in PAPER)
        elif isinstance(item, str) and item == "catalog":
            out.extend(load(name, tool_mass=mass) for name in catalog_names())
        elif isinstance(item, Model):
            out.append(item if tool_mass is None else load(item, tool_mass=tool_mass))
        elif isinstance(item, (str, os.PathLike)):
            out.append(load(item, tool_mass=mass))
        else:
            raise HarmonicError(f"variants: each variant must be a name, a path or a Model, got {item!r}")
    if not out:
        raise HarmonicError(f"variants: no variant given ({variants!r})")
    ids = [m.id or m.name for m in out]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        raise HarmonicError(f"variants: {sorted(dup)[0]!r} given twice (variant names must be unique)")
    return out


def _plain(x) -> str:
    """A number as plain text for messages (``600.0``, ``1e+300``; never ``np.float64(600.0)``)."""
    try:
        return repr(float(x))
    except (TypeError, ValueError):
        return repr(x)


def check_frequency(frequency) -> np.ndarray:
    """The frequencies [Hz] as a 1-D float array: real numbers (not bool, not text), finite, > 0, distinct.

    Examples
    --------
    >>> check_frequency([16, 30.5])
    array([16. , 30.5])
    >>> check_frequency([16, 16])
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: frequency 16.0 Hz is given twice (the frequencies must be distinct)
    >>> check_frequency([True])
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: frequency must be numbers in Hz, got True
    """
    raw = frequency if isinstance(frequency, np.ndarray) else np.asarray(frequency, dtype=object)
    if raw.dtype.kind not in "iuf":
        for x in np.atleast_1d(raw).ravel():
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
                raise HarmonicError(f"frequency must be numbers in Hz, got {x!r}")
    try:
        f = np.atleast_1d(np.asarray(frequency, dtype=float))
    except (TypeError, ValueError):
        raise HarmonicError(f"frequency must be numbers in Hz, got {frequency!r}") from None
    if f.ndim != 1 or f.size == 0:
        raise HarmonicError(f"frequency must be a non-empty 1-D list of values in Hz, got shape {f.shape}")
    if not (f.min() > 0 and f.max() < np.inf):     # two passes, no temporaries (NaN fails both)
        bad = ~(np.isfinite(f) & (f > 0))
        raise HarmonicError(f"frequency must be finite and > 0 Hz, got {_plain(f[bad][0])}")
    if f.size > 1 and not _monotonic(f):     # a sorted grid (the usual case) is distinct in one pass
        s = np.sort(f)
        same = s[1:] == s[:-1]
        if same.any():
            raise HarmonicError(f"frequency {_plain(s[1:][same][0])} Hz is given twice (the frequencies must be "
                                "distinct)")
    return f


def _monotonic(f: np.ndarray) -> bool:
    """True if ``f`` is strictly increasing or strictly decreasing (so its values are distinct); no sort, no copy
    of the size of ``f`` (blocks of :data:`_BLOCK` values)."""
    up = f[1] > f[0]
    for lo in range(0, f.size - 1, _BLOCK):
        hi = min(lo + _BLOCK, f.size - 1)
        a, b = f[lo:hi], f[lo + 1:hi + 1]
        if not (np.all(b > a) if up else np.all(b < a)):
            return False
    return True


_BLOCK = 1 << 16


def _check_scalar(value, name: str, *, allow_zero: bool) -> float:
    """A real number (not bool, not text), finite and > 0 (>= 0 with ``allow_zero``), or a one-line error."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise HarmonicError(f"{name} must be a number, got {value!r}")
    x = float(value)
    ok = math.isfinite(x) and (x >= 0 if allow_zero else x > 0)
    if not ok:
        raise HarmonicError(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite, got {_plain(x)}")
    return x


#: The force amplitude when neither ``force`` nor ``acceleration`` is given [N] (the paper's).
DEFAULT_FORCE = 200.0


def excitation(force, acceleration) -> tuple[float | None, float | None]:
    """Check the excitation options: ``(force, acceleration)``, exactly one of them a number.

    ``force=None`` and ``acceleration=None`` give the default force
    :data:`DEFAULT_FORCE`. Raises a one-line :class:`HarmonicError` for both given,
    or a value that is not > 0 and finite.

    Examples
    --------
    >>> excitation(None, None)
    (200.0, None)
    >>> excitation(None, 9.81)
    (None, 9.81)
    >>> excitation(100.0, 9.81)
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: give either force or acceleration, not both (force 100, acceleration 9.81)
    """
    if force is not None and acceleration is not None:
        raise HarmonicError(f"give either force or acceleration, not both (force {force:g}, "
                            f"acceleration {acceleration:g})" if _is_number(force) and _is_number(acceleration)
                            else "give either force or acceleration, not both")
    if acceleration is not None:
        return None, _check_scalar(acceleration, "acceleration", allow_zero=False)
    return _check_scalar(DEFAULT_FORCE if force is None else force, "force", allow_zero=False), None


def _is_number(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def at_acceleration(ds: xr.Dataset, acceleration: float) -> xr.Dataset:
    """A unit-force sweep or study (``force=1``) rescaled to a prescribed drive-point acceleration amplitude.

    At each frequency (and parameter value) ``F0 = A / |w^2 H_d|`` (:doc:`/guide/excitations`,
    :func:`harmonic.quantities.force_for_acceleration`), ``H_d`` the unit-force
    displacement of the drive point, the Dataset's ``displacement`` at
    ``drive_point``; the displacement scales with ``F0`` and every power (RMS
    powers, total; steady or window from rest, both linear responses to the force)
    with ``F0^2``; the shares do not change. Adds the variable ``force_amplitude``
    [N] and the attrs ``excitation = "acceleration"`` and ``acceleration``; drops the
    attr ``force_amplitude``. Works on dask-backed studies (lazy).

    Examples
    --------
    >>> import harmonic
    >>> ds = at_acceleration(harmonic.sweep("iso10068-z", [16.0, 90.0], force=1.0), 10.0)
    >>> a = ds.displacement.sel(point=3) * (2 * np.pi * ds.frequency) ** 2
    >>> np.abs(a).values.round(12)
    array([[10., 10.]])
    """
    drive = ds["drive_point"] - 1
    H = ds["displacement"].isel(point=drive.astype(int))
    H = H.drop_vars([c for c in H.coords if c not in H.dims])
    omega = 2.0 * np.pi * ds["frequency"]
    F0 = acceleration / abs(np.square(omega) * H)   # force_for_acceleration, on (lazy) DataArrays
    F0 = F0.transpose(*(d for d in ds["displacement"].dims if d != "point"))
    out = ds.copy()
    out["displacement"] = (ds["displacement"] * F0).assign_attrs(ds["displacement"].attrs)
    for name in ("inertia", "loss", "elasticity", "total"):
        if name in ds:
            out[name] = (ds[name] * np.square(F0)).assign_attrs(ds[name].attrs)
    out["force_amplitude"] = F0.assign_attrs(
        long_name="Force amplitude that gives the drive point the prescribed acceleration amplitude", units="N")
    out.attrs.pop("force_amplitude", None)
    out.attrs.pop("force_amplitude_units", None)
    out.attrs.update(excitation="acceleration", acceleration=float(acceleration), acceleration_units="m/s^2",
                     excitation_description=acceleration_description(float(acceleration)))
    check_result(out)                # an acceleration too large for double precision: one line, no inf
    return out


def sweep_bytes(nvariants: int, nfrequencies: int, npoints: int, *, window: float | None = None) -> float:
    """Estimated peak memory [bytes] of a sweep: the result and the kernels' working arrays.

    Per (variant, frequency, point) the result holds four float64 and one
    complex128 value (48 B); measured peaks add about a quarter of the result for
    the steady state and five times the result for the window measure. The
    window measure also works on the model's modal products, whatever the
    number of frequencies: :data:`WINDOW_WORK_BYTES` x n^2.4, a fit of the measured
    peaks of a chain at 20 frequencies, T = 300 s (19 MB at n = 10, 63 MB at 20,
    281 MB at 30, 589 MB at 40, 4.85 GB at 100: 75-84 kB x n^2.4, 48 kB at 20).

    Examples
    --------
    >>> sweep_bytes(5, 1000, 4) / 1e6
    1.25
    >>> round(sweep_bytes(1, 20, 100, window=300.0) / 1e9, 1)     # GB (measured: 4.85)
    5.7
    """
    result = float(nvariants) * float(nfrequencies) * (npoints * 48.0 + 8.0)
    if window is None:
        return result * 1.25
    return result * 6.0 + WINDOW_WORK_BYTES * float(npoints) ** 2.4


#: Working memory of the window measure per n^2.4 (n points) [bytes] (see :func:`sweep_bytes`): the
#: largest measured ratio (84 kB at n = 40) with a margin.
WINDOW_WORK_BYTES = 90e3


def check_size(models: Sequence[Model], nfrequencies: int, *, window: float | None = None,
               copies: float = 1.0) -> None:
    """Refuse in one line, before anything is allocated, a sweep that cannot fit in the available memory.

    Also sizes the largest model's dense matrices (n x n, for the solve).
    ``copies`` counts the result again for copies the caller makes.

    Examples
    --------
    >>> check_size(resolve_variants("all"), 10**9)
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: the sweep (5 variants x 1000000000 frequencies x 4 points) needs 1.25 TB of memory, ...
    """
    nmax = max(m.n for m in models)
    need = sweep_bytes(len(models), nfrequencies, nmax, window=window) * copies
    need += 16.0 * 8.0 * nmax * nmax          # M, C, K and the complex dynamic stiffness of the largest model
    check_memory(need, what=f"the sweep ({len(models)} variants x {nfrequencies} frequencies x {nmax} "
                            "points)",
                 hint="ask for fewer frequencies, variants or points, or sweep in pieces (harmonic study "
                      "--chunk writes to a file piece by piece)")


#: Models whose arrays :func:`model_arrays` keeps (least recently used first out) ...
ARRAYS_CACHE = 64

#: ... and at most this many bytes of them; a model larger than a quarter of it is not kept.
ARRAYS_CACHE_BYTES = 32 * 2**20


class _Key:
    """A model as a cache key: its hash computed once (hashing a Model walks all its points and elements)."""

    __slots__ = ("model", "hash")

    def __init__(self, model: Model):
        self.model, self.hash = model, hash((type(model), model))

    def __hash__(self) -> int:
        return self.hash

    def __eq__(self, other) -> bool:
        return type(other) is _Key and type(other.model) is type(self.model) and other.model == self.model


_ARRAYS: OrderedDict = OrderedDict()
_ARRAYS_LOCK = threading.Lock()
_ARRAYS_BYTES = [0]


def model_arrays(model: Model):
    """``(m, C, K)`` of a model, the tool mass on the drive point: (n,), (n, n), (n, n), read-only.

    Assembled (:func:`harmonic.assemble.assemble`) once per model and kept: a
    Model is immutable, so its arrays are a function of its value (the cache is
    keyed by the model's fields, as ``==`` compares them; a variant made with
    :func:`dataclasses.replace` or :meth:`Model.with_parameters` is another key).
    The arrays are shared between calls and therefore not writable; copy them to
    change them. At most :data:`ARRAYS_CACHE` models and :data:`ARRAYS_CACHE_BYTES`
    bytes are kept (least recently used dropped first).

    Examples
    --------
    >>> m, C, K = model_arrays(load("iso10068-z"))
    >>> m.shape, K.shape, K.flags.writeable
    ((3,), (3, 3), False)
    >>> model_arrays(load("iso10068-z"))[2] is K
    True
    """
    try:
        key = _Key(model)
    except TypeError:                     # pragma: no cover - a Model is hashable; a subclass may not be
        key = None
    if key is not None:
        with _ARRAYS_LOCK:
            hit = _ARRAYS.get(key)
            if hit is not None:
                _ARRAYS.move_to_end(key)
                return hit
    arrays = assemble(model.masses, model.stiffnesses, model.dampings, model.ends(),
                      drive=model.drive_index, tool_mass=model.tool_mass)
    for a in arrays:
        a.flags.writeable = False
    size = sum(a.nbytes for a in arrays)
    if key is not None and 4 * size <= ARRAYS_CACHE_BYTES:
        with _ARRAYS_LOCK:
            if key not in _ARRAYS:
                _ARRAYS[key] = arrays
                _ARRAYS_BYTES[0] += size
            while len(_ARRAYS) > ARRAYS_CACHE or _ARRAYS_BYTES[0] > ARRAYS_CACHE_BYTES:
                _ARRAYS_BYTES[0] -= sum(a.nbytes for a in _ARRAYS.popitem(last=False)[1])
    return arrays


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


def _fill(model: Model, i: int, f, force: float, window, data: dict, disp, total, names, done=None) -> None:
    """Variant ``i`` of the sweep's arrays (views (F, n)); :func:`_pad` puts NaN past the model's points.

    ``done``: the steady state's completion from :func:`harmonic.engine.steady.steady_response_many`
    (the kernel has run already); else computed here. The results are checked by :func:`_check`.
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
    names[i, :n] = model.labels


def _pad(models, data: dict, disp) -> None:
    """NaN past each model's points in the sweep's arrays (views (V, F, N) of point-major memory).

    The padding rows are fresh memory (their first write faults the pages in): they
    are written in pieces over the kernel's threads (numpy releases the GIL), so
    the faults are taken in parallel.
    """
    from .engine.compiled import _pool, threads

    rows = [(v, i, j) for i, model in enumerate(models) for j in range(model.n, disp.shape[-1])
            for v in (*data.values(), disp)]
    if not rows:
        return
    F = disp.shape[1]
    nt = max(1, min(threads(), len(rows) * F // _PAD_SPLIT))
    pieces = [(v, i, j, lo, min(lo + _PAD_PIECE, F)) for v, i, j in rows for lo in range(0, F, _PAD_PIECE)]

    def work(part):
        for v, i, j, lo, hi in part:
            v[i, lo:hi, j] = np.nan

    if nt == 1:
        work(pieces)
        return
    futures = [_pool(nt - 1).submit(work, pieces[t::nt]) for t in range(1, nt)]
    work(pieces[0::nt])
    for fut in futures:
        fut.result()


#: Padding values per piece of :func:`_pad`, and values per extra thread.
_PAD_PIECE, _PAD_SPLIT = 1 << 16, 1 << 18


def _check(models, f, force: float, data: dict, total, arrays) -> bool:
    """A one-line error for the first model whose results are not finite, or exact shares; never a silent NaN.

    :func:`harmonic.engine.steady.check_finite` per model, unless all the totals
    are clean (:func:`harmonic.engine.steady.all_clean`, one pass over all of them).
    Returns whether they were clean.
    """
    if not models or all_clean(total[:len(models)], f):
        return True
    for i, (model, (m, C, K)) in enumerate(zip(models, arrays)):
        fvec = np.zeros((1, model.n))
        fvec[0, model.drive_index] = force
        check_finite(m[None], C[None], K[None], f, fvec,
                     {"total": total[i][None], "share": data["share"][i, :, :model.n][None]}, name=model.id or model.name)
    return False


#: Small coordinates (at most this many bytes) whose pandas Index :func:`dataset` keeps ...
INDEX_BYTES = 4096

#: ... for this many distinct values (least recently used dropped first).
INDEX_CACHE = 64

_INDEXES: OrderedDict = OrderedDict()


def _pandas_index(x: np.ndarray):
    """``pd.Index(x)``; kept for small ``x`` (the variant names, the points), which recur from sweep to sweep.

    A pandas Index is immutable, and xarray's index takes a shallow copy of it to
    give it its name, so one Index can serve many Datasets. Building one of text
    values costs about 20-100 us (pandas infers its string type).
    """
    import pandas as pd

    if x.nbytes > INDEX_BYTES or x.dtype.kind not in "iuU":
        return pd.Index(x)
    key = (x.dtype.str, x.shape, x.tobytes())
    with _ARRAYS_LOCK:
        idx = _INDEXES.get(key)
        if idx is not None:
            _INDEXES.move_to_end(key)
            return idx
    idx = pd.Index(x)
    with _ARRAYS_LOCK:
        _INDEXES[key] = idx
        while len(_INDEXES) > INDEX_CACHE:
            _INDEXES.popitem(last=False)
    return idx


def dataset(data_vars: dict, coords: dict, attrs: dict) -> xr.Dataset:
    """``xr.Dataset(data_vars, coords=coords, attrs=attrs)`` for ``(dims, values, attrs)`` tuples, built directly.

    The public constructor checks and aligns what is already consistent here
    (about 0.5 ms of a 1000-frequency sweep's 2 ms); this builds the variables and
    the default indexes of the dimension coordinates itself (small ones reused,
    :func:`_pandas_index`). Falls back to the public constructor if this xarray
    lacks the internals (the test suite checks that both give identical Datasets).
    """
    import xarray as xr

    try:
        variables = {k: xr.Variable(d, np.asarray(x), a, fastpath=True) for k, (d, x, a) in (data_vars | coords).items()}
        indexes = {}
        for name, (d, x, _) in coords.items():
            if d == name or d == (name,):
                x = np.asarray(x)
                idx = xr.indexes.PandasIndex(_pandas_index(x), name, coord_dtype=x.dtype)
                indexes[name] = idx
                variables[name] = idx.create_variables({name: variables[name]})[name]
        return xr.Dataset._construct_direct(variables, set(coords), dims=None, attrs=dict(attrs), indexes=indexes)
    except Exception:      # pragma: no cover - other xarray versions
        return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def sweep(variants="all", frequency: Iterable[float] | float = PAPER_FREQUENCIES, *, force: float | None = None,
          tool_mass: float | None = None, window: float | None = None,
          acceleration: float | None = None) -> xr.Dataset:
    """RMS power of inertia, loss and elasticity at every point, over frequency and variants.

    Parameters
    ----------
    variants : "all", str, path, Model or list of them
        ``"all"`` is the paper's study (``iso10068-z``, ``dong2007-v1`` ... ``v4``);
        catalog names and model-file paths may be mixed.
    frequency : float or sequence of float
        Excitation frequencies [Hz], each > 0 (default: the paper's 16, 30, 60, 90 Hz).
    force : float or None, keyword-only
        Amplitude F0 of the sine force on the drive point [N]; None: 200 N (the
        paper's) unless ``acceleration`` is given.
    tool_mass : float or None, keyword-only
        Tool mass mN lumped on the drive point [kg] of every variant. None (the
        default): a Model keeps its own tool mass; catalog names and model files get
        the paper's 6 kg.
    window : float or None, keyword-only
        None: steady state (RMS over one period of the periodic response).
        T [s]: RMS over [0, T] of the response from rest (the paper: 300 s).
    acceleration : float or None, keyword-only
        Prescribed peak acceleration amplitude of the drive point [m/s^2], instead
        of ``force``: at each frequency the force amplitude is ``A / |w^2 H_d|``
        (steady-state unit-force response ``H_d``; :doc:`/guide/excitations`), recorded in the
        variable ``force_amplitude`` (variant, frequency) [N]; every power scales
        with its square (:func:`at_acceleration`).

    Returns
    -------
    xarray.Dataset
        See the module docstring. Global attrs: ``force_amplitude`` [N],
        ``tool_mass`` [kg] (a list, one per variant, if they differ), ``measure`` (``"steady"`` or ``"window"``),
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
    force, acceleration = excitation(force, acceleration)
    if acceleration is not None:          # the unit-force sweep, rescaled per frequency at the end
        return at_acceleration(sweep(variants, f, force=1.0, tool_mass=tool_mass, window=window), acceleration)
    parts = sweep_arrays(variants, f, force=force, tool_mass=tool_mass, window=window)
    ds = dataset(parts.data_vars, parts.coords, parts.attrs)
    if not parts.finite:
        check_result(ds)             # no inf, no stray NaN (an overflow or a 0/0 past double precision)
    return ds


@dataclass(frozen=True)
class SweepArrays:
    """A force-driven sweep as plain numpy arrays: what :func:`sweep` makes its Dataset of.

    Attributes
    ----------
    data_vars, coords : dict
        Name -> ``(dims, values, attrs)``, ``values`` a numpy array: the variables and
        coordinates of the sweep's Dataset (see the module docstring), in its order.
    attrs : dict
        The Dataset's global attrs.
    finite : bool
        True when every number is proven finite and NaN only pads points a variant
        lacks (see :func:`sweep_arrays`); False: :func:`harmonic.finite.check_result`
        of the Dataset is still due.
    """

    data_vars: dict
    coords: dict
    attrs: dict
    finite: bool

    def variable(self, name: str) -> np.ndarray:
        """The values of the variable or coordinate ``name``."""
        return (self.data_vars.get(name) or self.coords[name])[1]


def sweep_arrays(variants="all", frequency: Iterable[float] | float = PAPER_FREQUENCIES, *,
                 force: float | None = None, tool_mass: float | None = None,
                 window: float | None = None) -> SweepArrays:
    """The arrays of :func:`sweep` (force-driven) without building the Dataset: no xarray or pandas imported.

    Same parameters as :func:`sweep` (no ``acceleration``); ``dataset(r.data_vars,
    r.coords, r.attrs)`` of the result ``r`` is the Dataset :func:`sweep` returns, and
    :func:`harmonic.io.write_arrays` writes the same NetCDF file from it.

    ``finite`` is True for a steady-state sweep whose totals passed
    :func:`harmonic.engine.steady.all_clean` (every total finite and >= a tiny
    floor): each power ``P_j = w q_j |Z_j|^2 / sqrt 8``, ``q_j = K_jj + sqrt 3 C_jj w
    + m_j w^2 > 0``, is >= 0 and the total is their sum, so a finite total makes
    every power, every ``|Z_j|`` and every share ``100 P_j / total`` finite, with
    NaN only in the padding; the whole-array scan of
    :func:`harmonic.finite.check_result` would find nothing.

    Examples
    --------
    >>> r = sweep_arrays("iso10068-z", [16.0, 90.0])
    >>> r.variable("total").shape, r.finite, r.data_vars["total"][2]["units"]
    ((1, 2), True, 'W')
    """
    f = check_frequency(frequency)
    force, _ = excitation(force, None)
    force = _check_scalar(force, "force", allow_zero=False)
    if window is not None:
        window = _check_scalar(window, "window", allow_zero=False)
    models = resolve_variants(variants, tool_mass=tool_mass)
    check_size(models, f.size, window=window)
    masses = sorted({m.tool_mass for m in models})
    tool_mass = masses[0] if len(masses) == 1 else [m.tool_mass for m in models]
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
            done = steady_response_many([_problem(model, i, omega, force, data, disp, total, arrays[i])
                                         for i, model in enumerate(models)],
                                        stacked=data | {"displacement": disp, "total": total})
            del omega
    for i, model in enumerate(models):
        try:
            _fill(model, i, f, force, window, data, disp, total, names, done[i])
        except HarmonicError:
            _check(models[:i], f, force, data, total, arrays)     # the models before it are reported first
            raise
    clean = _check(models, f, force, data, total, arrays) and window is None
    _pad(models, data, disp)
    share = data.pop("share")
    dims = ("variant", "frequency", "point")
    return SweepArrays(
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
            "variant": ("variant", np.array([m.id or m.name for m in models]), {"long_name": "Model variant"}),
            "frequency": ("frequency", f, {"long_name": "Excitation frequency", "units": "Hz"}),
            "point": ("point", np.arange(1, nmax + 1), {"long_name": "Point of reduction (1-based)"}),
            "point_name": (("variant", "point"), names.astype(str), {"long_name": "Point of reduction"}),
            "point_id": (("variant", "point"),
                         np.array([[*m.point_ids, *[""] * (nmax - m.n)] for m in models], dtype=str),
                         {"long_name": "Point id in the model file"}),
            "point_segment": (("variant", "point"),
                              np.array([[*(p.segment or "" for p in m.points), *[""] * (nmax - m.n)] for m in models],
                                       dtype=str),
                              {"long_name": "Body segment of the point"}),
            "model_name": ("variant", np.array([m.name for m in models]), {"long_name": "Model"}),
            "drive_point": ("variant", np.array([m.drive_index + 1 for m in models]), {"long_name": "Drive point (1-based)"}),
        },
        {
            "title": "harmonic: RMS power distribution in hand-arm-tool models",
            "kind": "sweep",
            "excitation": "force",
            "excitation_description": force_description(force),
            "force_amplitude": force,
            "force_amplitude_units": "N",
            "tool_mass": tool_mass,
            "tool_mass_units": "kg",
            "measure": "steady" if window is None else "window",
            "measure_description": ("steady state: RMS over one period of the periodic response"
                                    if window is None else
                                    f"window from rest: RMS over [0, {window:g}] s of the response started at rest"),
            "harmonic_version": __version__,
        } | ({} if window is None else {"window": window, "window_units": "s"}),
        clean,
    )


#: What a sweep holds: variable -> (dims, units).
SWEEP_VARIABLES = {
    "inertia": (("variant", "frequency", "point"), "W"),
    "loss": (("variant", "frequency", "point"), "W"),
    "elasticity": (("variant", "frequency", "point"), "W"),
    "total": (("variant", "frequency"), "W"),
    "share": (("variant", "frequency", "point"), "%"),
}


def check_sweep(ds, *, name: str = "the Dataset", extra_dims: bool = False) -> None:
    """Raise a one-line :class:`HarmonicError` unless ``ds`` holds a sweep as :func:`harmonic.sweep` makes it.

    Checked without trusting the file: the power variables exist, are real
    numbers (float), have the sweep's dims (``extra_dims`` allows a study's extra
    parameter or sample dims) and the units ``W`` (``%`` for ``share``); the
    frequency coordinate is finite and > 0 Hz; ``point_name`` and ``point_segment``, if
    present, are text over (variant, point). ``name`` starts the message.

    Examples
    --------
    >>> import harmonic
    >>> ds = harmonic.sweep("iso10068-z", [16.0])
    >>> check_sweep(ds)
    >>> ds.total.attrs["units"] = "kW"
    >>> check_sweep(ds, name="file 'x.nc'")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: file 'x.nc': variable 'total' has units 'kW', expected 'W'
    """
    import xarray as xr

    if not isinstance(ds, xr.Dataset):
        raise HarmonicError(f"{name} is not a harmonic sweep (an xarray.Dataset), got {type(ds).__name__}")
    for var, (dims, units) in SWEEP_VARIABLES.items():
        if var not in ds.data_vars:
            raise HarmonicError(f"{name} is not a harmonic sweep (variable {var!r} missing)")
        v = ds[var]
        if v.dtype.kind != "f":
            raise HarmonicError(f"{name}: variable {var!r} must hold real numbers, got dtype {v.dtype}")
        have = set(map(str, v.dims))
        if not set(dims) <= have or (not extra_dims and have != set(dims)):
            raise HarmonicError(f"{name}: variable {var!r} has dims ({', '.join(map(str, v.dims))}), expected "
                                f"({', '.join(dims)}{', ...' if extra_dims else ''})")
        if str(v.attrs.get("units")) != units:
            raise HarmonicError(f"{name}: variable {var!r} has units {v.attrs.get('units')!r}, expected {units!r}")
    f = ds["frequency"]
    fv = f.values if f.dtype.kind in "fiu" else None
    if fv is not None and ds.attrs.get("kind") == "respond":
        fv = fv[~np.isnan(fv)]            # harmonic.respond: NaN where the excitations share no fundamental
    if fv is None or not bool(np.all(np.isfinite(fv) & (fv > 0))):
        raise HarmonicError(f"{name}: the frequency coordinate must be finite numbers > 0 (Hz)")
    if "units" in f.attrs and str(f.attrs["units"]) != "Hz":
        raise HarmonicError(f"{name}: the frequency has units {f.attrs['units']!r}, expected 'Hz'")
    for coord in ("point_name", "point_segment"):
        if coord in ds.coords:
            c = ds[coord]
            if c.dtype.kind not in "UO" or set(map(str, c.dims)) != {"variant", "point"}:
                raise HarmonicError(f"{name}: coordinate {coord!r} must be text over (variant, point)")
