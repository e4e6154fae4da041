"""Models from measurements: fit lumped parameters to measured impedance, apparent mass or transmissibility.

Every model of the catalog was obtained this way (ISO 10068's x/y/z models from
the mean driving-point impedance, Dong et al.'s from impedance and
transmissibility together). :func:`fit` adjusts the ``free`` parameters of a model
(names of :meth:`harmonic.Model.parameters`) to one or several measured curves
(:mod:`harmonic.fitdata`).

Method
------
- Parameters are fitted as ``theta = ln p`` (positive), within bounds (default: a
  factor 10 either side of the model's value).
- Residual at every measured frequency: ``w_m (ln|q_model| - ln|q_data|)`` and
  ``w_p arg(q_model / q_data)`` [rad], i.e. the real and imaginary parts of
  ``ln(q_model / q_data)``; the cost is half the sum of squares.
- Jacobian: analytic, by direct differentiation of the steady solve
  (``dH/dp = -D^{-1} (dD/dp) H``, :mod:`harmonic.fitkernel`).
- Search: the cost surface has local minima (ISO 10068 x's own impedance, every
  parameter free: most local fits from 40 % off stop in a nearby one), so by
  default several starts -- the model's own values and log-uniform draws within
  the bounds -- are run together by a batched Levenberg-Marquardt, and the best is kept;
  ``starts="global"`` runs scipy's ``differential_evolution`` in log space first.
- Standard errors: with ``J`` the Jacobian of the residual in ``theta`` at the
  optimum, N residuals and P free parameters, ``cov(theta) = s^2 (J^T J)^{-1}``,
  ``s^2 = |r|^2 / (N - P)``; ``stderr(p) = p sqrt(cov_ii)`` (first order, the
  delta method), ``correlation_ij = cov_ij / sqrt(cov_ii cov_jj)``.

Warnings (:class:`FitWarning`, also kept in :attr:`FitResult.warnings`): a
parameter that does not change the fitted curves, a near-singular Jacobian
(condition number of the column-scaled Jacobian above 1e8), a pair with
``|correlation| > 0.99``, a parameter on a bound.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import HarmonicError
from .fitkernel import Problem, levenberg_marquardt
from .model import Model

__all__ = ["fit", "FitResult", "FitWarning", "check_free", "default_bounds", "DEFAULT_STARTS", "BOUND_FACTOR",
           "CORRELATION_LIMIT", "CONDITION_LIMIT", "MAX_ITERATIONS"]

#: Starts of the default multi-start search (the model's values and log-uniform draws within the bounds).
DEFAULT_STARTS = 16
#: Iterations of a start at most (sloppy models crawl along curved valleys).
MAX_ITERATIONS = 1000
#: Default bounds: the model's value divided and multiplied by this factor.
BOUND_FACTOR = 10.0
#: A pair of parameters with a larger |correlation| is reported as not separately identifiable.
CORRELATION_LIMIT = 0.99
#: A column-scaled Jacobian with a larger condition number is reported as near-singular.
CONDITION_LIMIT = 1e8

_STATUS = {1: "the step fell below 1e-10 (relative)", 2: "the cost changed by less than 1e-14 of itself",
           3: "the gradient vanished", 4: "no step lowers the cost any further", 0: "the iteration limit was reached",
           -1: "the cost is not finite"}


class FitWarning(UserWarning):
    """A fitted parameter that is not identifiable from the data, or sits on a bound."""


@dataclass(frozen=True)
class FitResult:
    """The result of :func:`fit`.

    Attributes
    ----------
    model : Model
        The fitted model (free parameters replaced).
    parameters, stderr : dict of str to float
        Fitted values and their standard errors (SI), by name, free parameters only.
    correlation : xarray.DataArray
        (parameter, other) correlation matrix of the fitted parameters.
    residual : xarray.Dataset
        Per curve and frequency: measured and fitted values, the modulus error [dB]
        and the phase error [deg]; attrs ``<curve>_rms_db`` and ``<curve>_rms_deg``.
    cost : float
        Half the sum of squared weighted residuals at the optimum.
    success : bool
        The best start converged.
    message : str
        How it converged and how many starts reached the best cost.
    warnings : tuple of str
        The identifiability and bound warnings (also issued as :class:`FitWarning`).
    start_costs : ndarray
        The final cost of every start.
    nfev : int
        Residual-and-Jacobian evaluations (each for all unfinished starts).
    """

    model: Model
    parameters: dict
    stderr: dict
    correlation: object
    residual: object
    cost: float
    success: bool
    message: str
    warnings: tuple = ()
    start_costs: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    nfev: int = 0

    def quality(self) -> dict:
        """RMS modulus error [dB] and phase error [deg] per curve: ``{name: (rms_db, rms_deg)}``."""
        a = self.residual.attrs
        return {name: (a[f"{name}_rms_db"], a[f"{name}_rms_deg"]) for name in a.get("curves", ())}


def check_free(model: Model, free) -> tuple[str, ...]:
    """The free parameter names, checked: known, distinct, at least one; a comma-separated string is split.

    Examples
    --------
    >>> import harmonic
    >>> check_free(harmonic.load("iso10068-z"), "z1.mass, z1-z2.k")
    ('z1.mass', 'z1-z2.k')
    >>> check_free(harmonic.load("iso10068-z"), "z9.mass")
    Traceback (most recent call last):
    ...
    harmonic.errors.HarmonicError: free: unknown parameter 'z9.mass' for model 'iso10068-z'; known: z1.mass, z2.mass, z3.mass, ground-z1.k, ground-z1.c, z1-z2.k, z1-z2.c, z2-z3.k, z2-z3.c, tool_mass
    """
    if isinstance(free, str):
        free = [s.strip() for s in free.split(",") if s.strip()]
    elif not isinstance(free, (Sequence, set, frozenset)) or any(not isinstance(s, str) for s in free):
        raise HarmonicError(f"free must be parameter names (a list or a comma-separated string), got {free!r}")
    free = tuple(free)
    if not free:
        raise HarmonicError("free: no parameter to fit (give one or more names of Model.parameters())")
    known = model.parameters()
    for name in free:
        if name not in known:
            raise HarmonicError(f"free: unknown parameter {name!r} for model {model.id or model.name!r}; "
                                f"known: {', '.join(known)}")
    dup = next((s for i, s in enumerate(free) if s in free[:i]), None)
    if dup is not None:
        raise HarmonicError(f"free: parameter {dup!r} is given twice")
    return free


def default_bounds(model: Model, free, bounds=None) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (P,) [SI] of the free parameters: ``bounds[name] = (lo, hi)`` or the default.

    The default is the model's value divided and multiplied by :data:`BOUND_FACTOR`;
    a parameter whose value is 0 needs explicit bounds.
    """
    values = model.parameters()
    bounds = {} if bounds is None else bounds
    if not isinstance(bounds, Mapping):
        raise HarmonicError(f"bounds must be a mapping name -> (lower, upper), got {bounds!r}")
    for name in bounds:
        if name not in free:
            raise HarmonicError(f"bounds: {name!r} is not a free parameter ({', '.join(free)})")
    lo, hi = np.empty(len(free)), np.empty(len(free))
    for i, name in enumerate(free):
        if name in bounds:
            b = bounds[name]
            try:
                a, c = (float(x) for x in b)
            except (TypeError, ValueError):
                raise HarmonicError(f"bounds[{name!r}] must be two numbers (lower, upper), got {b!r}") from None
            if not (math.isfinite(a) and math.isfinite(c) and 0 < a < c):
                raise HarmonicError(f"bounds[{name!r}] must satisfy 0 < lower < upper (finite), got {b!r}")
            lo[i], hi[i] = a, c
        elif values[name] > 0:
            lo[i], hi[i] = values[name] / BOUND_FACTOR, values[name] * BOUND_FACTOR
        else:
            raise HarmonicError(f"free: {name!r} is 0 in the model and is fitted in log space: give bounds[{name!r}]")
    return lo, hi


def _starts(problem: Problem, lo, hi, starts, rng) -> np.ndarray:
    """Start points in theta (S, P)."""
    P = lo.size
    own = np.clip(np.log(np.where(problem.values[problem.free_index] > 0, problem.values[problem.free_index],
                                  np.sqrt(lo * hi))), np.log(lo), np.log(hi))
    if starts is None:
        starts = DEFAULT_STARTS
    if isinstance(starts, (int, np.integer)) and not isinstance(starts, bool):
        if starts < 1:
            raise HarmonicError(f"starts must be >= 1, got {starts!r}")
        draws = rng.uniform(np.log(lo), np.log(hi), size=(int(starts) - 1, P))
        return np.vstack([own[None], draws])
    try:
        arr = np.array(starts, dtype=float, ndmin=2)
    except (TypeError, ValueError):
        raise HarmonicError(f"starts must be a number of starts, 'global', or an array (S, {P}) of parameter "
                            f"values, got {starts!r}") from None
    if arr.shape[-1] != P or arr.ndim != 2 or not (np.isfinite(arr).all() and (arr > 0).all()):
        raise HarmonicError(f"starts must be an array (S, {P}) of positive parameter values, got shape {arr.shape}")
    return np.clip(np.log(arr), np.log(lo), np.log(hi))


def _global(problem: Problem, lo, hi, seed, progress) -> np.ndarray:
    """Differential evolution on the cost in theta (population vectorised); its best and its final population."""
    from scipy.optimize import differential_evolution

    def cost(x):                                       # x: (P, S) -> (S,)
        r = problem.residual(np.atleast_2d(x.T))
        c = 0.5 * np.einsum("sn,sn->s", r, r)
        return np.where(np.isfinite(c), c, np.inf)

    out = differential_evolution(cost, list(zip(np.log(lo), np.log(hi))), vectorized=True, updating="deferred",
                                 polish=False, seed=seed, tol=1e-8, maxiter=300, disp=bool(progress))
    pop = out.population if hasattr(out, "population") else np.zeros((0, lo.size))
    order = np.argsort(out.population_energies)[:7] if hasattr(out, "population_energies") else []
    return np.vstack([out.x[None], pop[order]])


class _bar:
    """A tqdm bar on stderr of the starts finished (updated after every iteration of the batched search)."""

    def __init__(self, starts: int):
        from tqdm import tqdm

        self.starts = starts
        self.bar = tqdm(total=starts, desc="fit", unit="start", leave=False)

    def __call__(self, active: int) -> None:
        self.bar.update(self.starts - active - self.bar.n)

    def close(self) -> None:
        self.bar.close()


def fit(model, data, *, free, quantity="impedance", weights=None, bounds=None, starts=None,
        progress: bool = False, seed: int = 0, tool_mass: float | None = None) -> FitResult:
    """Fit the free parameters of a model to measured curves.

    Parameters
    ----------
    model : Model, catalog name or model-file path
        The structure and the values of the fixed parameters; the free ones start
        from its values. Names and paths are loaded with ``tool_mass`` (default 0:
        a measured hand impedance excludes the handle's mass).
    data : DataArray, Dataset, CSV path or mapping of them
        The measured complex curves with a ``frequency`` coordinate [Hz]
        (:mod:`harmonic.fitdata`).
    free : sequence of str or str, keyword-only
        Names of :meth:`Model.parameters` to fit (``"z1.mass"``, ``"z1-z2.k"``, ...),
        or one comma-separated string.
    quantity : str or mapping, keyword-only
        ``"impedance"``, ``"apparent_mass"`` or ``"transmissibility:<point id>"``;
        a mapping ``curve name -> quantity`` for several curves.
    weights : None, number, (modulus, phase) or mapping, keyword-only
        Weights of the log-modulus and phase residuals (default 1 and 1 per radian).
    bounds : mapping, keyword-only
        ``name -> (lower, upper)`` [SI]; default: the model's value / 10 and x 10.
    starts : None, int, "global" or array (S, P), keyword-only
        None: :data:`DEFAULT_STARTS` starts (the model's values and log-uniform
        draws within the bounds); an int: that many (1: a local fit from the
        model's values); ``"global"``: differential evolution, then local fits from
        its best points; an array: the start values (S, P) in ``free`` order.
    progress : bool, keyword-only
        A progress bar of the starts finished (stderr); with ``starts="global"`` also
        the differential-evolution generations.
    seed : int, keyword-only
        Seed of the random starts (reproducible by default).
    tool_mass : float or None, keyword-only
        Tool mass [kg] for a model given by name or path (None: 0); a Model keeps its own.

    Returns
    -------
    FitResult

    Raises
    ------
    HarmonicError
        Bad data (non-positive, duplicate or NaN frequencies, NaN values, a phase
        beyond 2 pi declared in radians), an unknown or repeated parameter name, an
        empty free set, bad bounds, weights or starts (one line).

    Examples
    --------
    Recover ISO 10068 z's stiffnesses from its own impedance, starting 40 % off:

    >>> import harmonic, xarray as xr
    >>> from harmonic.fitkernel import model_curve
    >>> iso = harmonic.load("iso10068-z", tool_mass=0.0)
    >>> f = np.array(harmonic.quantities.THIRD_OCTAVES)
    >>> data = xr.DataArray(model_curve(iso, "impedance", f), coords={"frequency": f}, dims="frequency")
    >>> free = ["ground-z1.k", "z1-z2.k", "z2-z3.k"]
    >>> start = iso.with_parameters(**{k: 1.4 * v for k, v in iso.parameters().items() if k in free})
    >>> res = harmonic.fit(start, data, free=free)
    >>> res.success, {k: round(v, 6) for k, v in res.parameters.items()}
    (True, {'ground-z1.k': 2495.0, 'z1-z2.k': 299400.0, 'z2-z3.k': 5335.0})
    """
    from .catalog import load
    from .fitdata import curves, targets

    if not isinstance(model, Model):
        model = load(model, tool_mass=0.0 if tool_mass is None else tool_mass)
    free = check_free(model, free)
    items = curves(data, quantity)
    names = [c.name for c in items]
    dup = next((s for i, s in enumerate(names) if s in names[:i]), None)
    if dup is not None:
        raise HarmonicError(f"data: two curves are named {dup!r}")
    problem = Problem(model, free, targets(model, items, weights))
    lo, hi = default_bounds(model, free, bounds)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
        raise HarmonicError(f"seed must be an integer, got {seed!r}")
    rng = np.random.default_rng(seed)
    if isinstance(starts, str):
        if starts != "global":
            raise HarmonicError(f"starts must be a number of starts, 'global', or an array, got {starts!r}")
        theta0 = _global(problem, lo, hi, seed, progress)
    else:
        theta0 = _starts(problem, lo, hi, starts, rng)
    nres = 2 * sum(c.frequency.size for c in items)
    if nres < len(free):
        raise HarmonicError(f"data: {nres} residuals (2 per frequency) for {len(free)} free parameters; "
                            "a fit needs at least as many")
    bar = _bar(theta0.shape[0]) if progress else None
    try:
        theta, cost, status, iterations, nfev = levenberg_marquardt(
            problem.residual_jacobian, theta0, np.log(lo), np.log(hi), residual=problem.residual,
            max_iter=MAX_ITERATIONS, callback=None if bar is None else bar)
    finally:
        if bar is not None:
            bar.close()
    cost = np.where(np.isfinite(cost), cost, np.inf)
    best = int(np.argmin(cost))
    return _result(problem, items, theta[best], float(cost[best]), int(status[best]), cost, lo, hi, best,
                   int(iterations[best]), nfev)


def _covariance(J: np.ndarray, cost: float):
    """``s^2 (J^T J)^{-1}`` by the SVD, the condition number of the column-scaled J, the null directions."""
    N, P = J.shape
    s2 = 2.0 * cost / (N - P) if N > P else math.nan
    norms = np.linalg.norm(J, axis=0)
    scaled = J / np.where(norms > 0, norms, 1.0)
    _, sv, Vt = np.linalg.svd(scaled, full_matrices=False)
    cond = sv[0] / sv[-1] if sv[-1] > 0 else math.inf
    ok = sv > sv[0] * 1e-12
    inv = (Vt[ok].T / sv[ok] ** 2) @ Vt[ok]
    cov = s2 * inv / np.outer(np.where(norms > 0, norms, 1.0), np.where(norms > 0, norms, 1.0))
    null = np.abs(Vt[~ok]).max(axis=0) > 1e-6 if (~ok).any() else np.zeros(P, bool)
    null |= norms <= 1e-10 * norms.max()               # a parameter the fitted curves do not depend on
    return cov, cond, null, Vt[-1]


def _result(problem: Problem, items, theta, cost, status, costs, lo, hi, best, iterations, nfev) -> FitResult:
    from ._xarray import xr

    free = problem.free
    r, J = problem.residual_jacobian(theta[None])
    r, J = r[0], J[0]
    p = np.exp(theta)
    cov, cond, null, weakest = _covariance(J, cost)
    se_theta = np.sqrt(np.maximum(np.diag(cov), 0.0))
    se_theta[null] = math.inf
    stderr = p * se_theta
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se_theta, se_theta)
    corr[null, :] = np.nan
    corr[:, null] = np.nan
    np.fill_diagonal(corr, 1.0)
    notes = []
    for i in np.nonzero(null)[0]:
        notes.append(f"{free[i]} is not identifiable: the fitted curves do not determine it (its standard error is "
                     "infinite)")
    if not null.any() and cond > CONDITION_LIMIT:
        combo = ", ".join(f"{free[i]}" for i in np.argsort(-np.abs(weakest))[:3])
        notes.append(f"the Jacobian is near-singular (condition number {cond:.3g}): the least determined "
                     f"combination involves {combo}")
    for i in range(len(free)):
        for j in range(i + 1, len(free)):
            if abs(corr[i, j]) > CORRELATION_LIMIT:
                notes.append(f"{free[i]} and {free[j]} are not separately identifiable (correlation {corr[i, j]:.4f})")
    for i, name in enumerate(free):
        if theta[i] <= np.log(lo[i]) + 1e-9 or theta[i] >= np.log(hi[i]) - 1e-9:
            side = "lower" if theta[i] <= np.log(lo[i]) + 1e-9 else "upper"
            notes.append(f"{name} = {p[i]:.6g} is on its {side} bound; widen bounds[{name!r}]")
    for note in notes:
        warnings.warn(note, FitWarning, stacklevel=3)
    fitted = dict(zip(free, (float(x) for x in p)))
    model = problem.model.with_parameters(**fitted)
    ok = status in (1, 2, 3, 4) and math.isfinite(cost)
    near = int(np.sum(costs <= cost * (1 + 1e-6) + 1e-26 * problem.residual(theta[None]).size))
    message = (f"{'converged' if ok else 'did not converge'}: {_STATUS.get(status, status)} after {iterations} "
               f"iterations (start {best + 1} of {costs.size}; {near} of {costs.size} starts reached the best cost)")
    corr_da = xr.DataArray(corr, dims=("parameter", "other"), coords={"parameter": list(free), "other": list(free)},
                           attrs={"long_name": "Correlation of the fitted parameters", "units": "1"})
    return FitResult(model=model, parameters=fitted, stderr=dict(zip(free, (float(x) for x in stderr))),
                     correlation=corr_da, residual=_residual_dataset(problem, items, theta), cost=cost, success=ok,
                     message=message, warnings=tuple(notes), start_costs=np.asarray(costs), nfev=nfev)


_UNITS = {"impedance": "N s/m", "apparent_mass": "kg", "transmissibility": "1"}


def _residual_dataset(problem: Problem, items, theta):
    """Per curve and frequency: measured, fitted, modulus error [dB], phase error [deg] (NaN off its frequencies)."""
    from ._xarray import xr

    fitted = problem.model_values(theta)
    f = problem.frequency
    data, attrs = {}, {"curves": [c.name for c in items]}
    for c, model_q, where in zip(items, fitted, problem.where):
        def full(x, dtype):
            out = np.full(f.size, np.nan, dtype=dtype)
            out[slice(None) if where is None else where] = x
            return out
        ratio = model_q / c.values
        db = 20.0 * np.log10(np.abs(ratio))
        deg = np.degrees(np.angle(ratio))
        what = c.quantity.replace("_", " ") + (f" of {c.point}" if c.point else "")
        units = _UNITS[c.quantity]
        data[f"{c.name}_measured"] = ("frequency", full(c.values, complex), {"long_name": f"Measured {what}",
                                                                              "units": units})
        data[f"{c.name}_fitted"] = ("frequency", full(model_q, complex), {"long_name": f"Fitted model's {what}",
                                                                           "units": units})
        data[f"{c.name}_modulus_error"] = ("frequency", full(db, float), {
            "long_name": f"Modulus error of the {what}, 20 log10(|fitted| / |measured|)", "units": "dB"})
        data[f"{c.name}_phase_error"] = ("frequency", full(deg, float), {
            "long_name": f"Phase error of the {what}, arg(fitted / measured)", "units": "deg"})
        attrs[f"{c.name}_rms_db"] = float(np.sqrt(np.mean(db**2)))
        attrs[f"{c.name}_rms_deg"] = float(np.sqrt(np.mean(deg**2)))
        attrs[f"{c.name}_quantity"] = c.quantity + (f":{c.point}" if c.point else "")
    return xr.Dataset(data, coords={"frequency": ("frequency", f, {"long_name": "Frequency", "units": "Hz"})},
                      attrs=attrs)
