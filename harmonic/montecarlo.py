"""Monte Carlo over body parameters: person-to-person spread of the models, and its summaries.

:func:`montecarlo` draws every chosen parameter of every variant as
``p = p0 * x`` with a random factor ``x`` of mean 1 and coefficient of variation
``cv`` (the "spread"), and runs the whole sample through :func:`harmonic.study.run_study`
in one vectorised call (dims ``variant, sample, frequency, point``).

Distributions of the factor (mean 1, standard deviation cv; G standard normal):

- ``"lognormal"`` (default): ``x = exp(s G - s^2/2)``, ``s^2 = ln(1 + cv^2)``;
- ``"normal"``: ``x = 1 + cv G`` (a draw <= 0 is an error: lower the spread);
- ``"uniform"``: ``x = 1 + cv sqrt(3) (2 Phi(G) - 1)`` (Phi the normal CDF).

Correlated draws: ``G = N L^T`` with N independent standard normals and L the
Cholesky factor of the correlation matrix, which is therefore the correlation
of the underlying normals (of ``ln x`` for the log-normal, a Gaussian copula for
the uniform).

Reproducibility: each variant has its own stream,
``numpy.random.default_rng(SeedSequence(seed, spawn_key=(crc32(variant id),)))``,
so the draws of a variant depend only on the seed, its id, its parameters and
the sample count: they do not change when other variants are added. The draws
of different variants are *independent* (different people measured for each
model), which is also how :func:`montecarlo_summary` forms the Table 5 error of a
variant against the reference: sample i of the variant against sample i of the
reference, both drawn with the same spread.
"""

from __future__ import annotations

import fnmatch
import math
import zlib
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import xarray as xr

from .catalog import REFERENCE
from .errors import HarmonicError
from .model import SEGMENTS, Model
from .study import _resolve, _scalar, check_parameter_values, drop_varied_attrs, order_parameters, run_study
from .sweep import PAPER_FREQUENCIES, check_frequency

__all__ = ["DISTRIBUTIONS", "body_parameters", "draw_factors", "montecarlo", "montecarlo_summary"]

#: Distributions of the multiplicative factor.
DISTRIBUTIONS = ("lognormal", "normal", "uniform")


def body_parameters(model: Model) -> tuple[str, ...]:
    """The default Monte Carlo parameters: every body mass, k and c (not the tool mass, not the force).

    Examples
    --------
    >>> from harmonic import load
    >>> len(body_parameters(load("dong2007-v1")))    # 4 masses + 5 elements x (k, c)
    14
    """
    return tuple(name for name in model.parameters() if name != "tool_mass")


def _correlation_matrix(correlation, size: int) -> np.ndarray | None:
    if correlation is None:
        return None
    if np.ndim(correlation) == 0:
        rho = float(correlation)
        R = np.full((size, size), rho)
        np.fill_diagonal(R, 1.0)
    else:
        R = np.asarray(correlation, dtype=float)
        if R.shape != (size, size):
            raise HarmonicError(f"correlation must be a scalar or a ({size}, {size}) matrix for the "
                                f"{size} parameters, got shape {R.shape}")
    if not (np.all(np.isfinite(R)) and np.allclose(R, R.T) and np.allclose(np.diag(R), 1.0)):
        raise HarmonicError("correlation must be a finite symmetric matrix with unit diagonal")
    try:
        np.linalg.cholesky(R)
    except np.linalg.LinAlgError:
        raise HarmonicError("correlation matrix is not positive definite") from None
    return R


def draw_factors(samples: int, cv, *, rng: np.random.Generator, distribution: str = "lognormal",
                 correlation=None) -> np.ndarray:
    """Random multiplicative factors of mean 1 and coefficient of variation ``cv``.

    Parameters
    ----------
    samples : int
        Number of draws S.
    cv : array_like, shape (P,)
        Coefficient of variation of each parameter (>= 0).
    rng : numpy.random.Generator, keyword-only
    distribution : {"lognormal", "normal", "uniform"}, keyword-only
    correlation : None, float or array (P, P), keyword-only
        Correlation of the underlying standard normals (see the module docstring).

    Returns
    -------
    ndarray, shape (S, P)

    Examples
    --------
    >>> x = draw_factors(200_000, [0.15, 0.0], rng=np.random.default_rng(1))
    >>> x.mean(axis=0).round(2).tolist(), x.std(axis=0).round(2).tolist()
    ([1.0, 1.0], [0.15, 0.0])
    """
    cv = np.atleast_1d(np.asarray(cv, dtype=float))
    if distribution not in DISTRIBUTIONS:
        raise HarmonicError(f"distribution must be one of {', '.join(DISTRIBUTIONS)}, got {distribution!r}")
    G = rng.standard_normal((samples, cv.size))
    R = _correlation_matrix(correlation, cv.size)
    if R is not None:
        G = G @ np.linalg.cholesky(R).T
    if distribution == "lognormal":
        s = np.sqrt(np.log1p(cv**2))
        return np.exp(s * G - 0.5 * s**2)
    if distribution == "normal":
        x = 1.0 + cv * G
        if (x <= 0).any():
            raise HarmonicError(f"spread: a normal draw gave a factor <= 0 ({float(x.min()):.3g}); "
                                "lower the spread or use distribution='lognormal'")
        return x
    from scipy.special import ndtr

    return 1.0 + cv * math.sqrt(3.0) * (2.0 * ndtr(G) - 1.0)


def _cv_of(name: str, spread) -> float:
    """The coefficient of variation of a parameter: a scalar, or the first matching key (fnmatch) of a dict."""
    if isinstance(spread, Mapping):
        for pattern, value in spread.items():
            if fnmatch.fnmatchcase(name, pattern):
                return float(value)
        return 0.0
    return float(spread)


def _check_spread(spread) -> None:
    values = spread.values() if isinstance(spread, Mapping) else [spread]
    for value in values:
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise HarmonicError(f"spread must be a number (coefficient of variation), got {value!r}") from None
        if not (math.isfinite(x) and x >= 0):
            raise HarmonicError(f"spread must be >= 0 and finite, got {value!r}")


def _rng(seed: int, vid: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(zlib.crc32(vid.encode()),)))


def montecarlo(variants="all", frequency: Iterable[float] | float = PAPER_FREQUENCIES, *, samples: int,
               spread: float | Mapping[str, float] = 0.15, seed: int | None = None,
               distribution: str = "lognormal", correlation=None, parameters: Sequence[str] | None = None,
               window: float | None = None, force: float = 200.0, tool_mass: float = 6.0,
               chunks=None, progress=None) -> xr.Dataset:
    """RMS powers over a random sample of body parameters, in one vectorised call.

    Parameters
    ----------
    variants : "all", str, path, Model or list of them
        As in :func:`harmonic.sweep`.
    frequency : float or sequence of float
        Frequencies [Hz].
    samples : int, keyword-only
        Number of draws per variant (the ``sample`` dim).
    spread : float or mapping, keyword-only
        Coefficient of variation of the factors: one value for all, or a dict of
        parameter names or fnmatch patterns (``{"*.mass": 0.1, "*.k": 0.2}``; the
        first matching key wins, unmatched parameters stay fixed).
    seed : int or None, keyword-only
        Seed of the draws; None draws fresh entropy, recorded in the ``seed`` attr.
    distribution : {"lognormal", "normal", "uniform"}, keyword-only
    correlation : None, float or array (P, P), keyword-only
        Correlation of the draws within a variant: a scalar for all pairs, or a
        matrix in the order of ``parameters`` (then ``parameters`` must be given
        and every variant must have them all).
    parameters : sequence of str, keyword-only
        Names to draw (see :mod:`harmonic.study`); default all body masses, k and c
        of each variant (:func:`body_parameters`). A name a variant lacks is skipped
        for that variant; a name no variant has is an error.
    window, force, tool_mass, chunks, progress : keyword-only
        As in :func:`harmonic.study.study`.

    Returns
    -------
    xarray.Dataset
        The variables of :func:`harmonic.sweep` with dims ``(variant, sample,
        frequency, point)``, plus ``factor`` (variant, sample, parameter): the drawn
        factors (NaN where a variant lacks the parameter, 1 where its cv is 0). Attrs:
        ``seed``, ``samples``, ``distribution``, ``spread``, ``correlation``.

    Examples
    --------
    >>> ds = montecarlo("iso10068-z", [16.0], samples=1000, seed=1)
    >>> ds.total.dims
    ('variant', 'sample', 'frequency')
    >>> q = ds.total.quantile([0.05, 0.5, 0.95], "sample").values.ravel().round(0)
    >>> q.tolist()
    [87.0, 114.0, 147.0]
    >>> bool((montecarlo("iso10068-z", [16.0], samples=1000, seed=1).total == ds.total).all())
    True
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise HarmonicError(f"samples must be a positive integer, got {samples!r}")
    samples = int(samples)
    if seed is None:
        seed = int(np.random.SeedSequence().entropy)
    elif isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise HarmonicError(f"seed must be a non-negative integer, got {seed!r}")
    _check_spread(spread)
    f = check_frequency(frequency)
    force = _scalar(force, "force")
    tool_mass = _scalar(tool_mass, "tool_mass")
    models = _resolve(variants, tool_mass)
    if parameters is not None:
        parameters = list(parameters)
        known = {name for mod in models for name in (*mod.parameters(), "force")}
        for name in parameters:
            if name not in known:
                raise HarmonicError(f"parameters: unknown parameter {name!r}; known: {', '.join(sorted(known))}")
    if isinstance(spread, Mapping):
        every = {name for mod in models for name in (parameters or body_parameters(mod))}
        for pattern in spread:
            if not any(fnmatch.fnmatchcase(name, pattern) for name in every):
                raise HarmonicError(f"spread: key {pattern!r} matches no parameter that is drawn")
    if correlation is not None and np.ndim(correlation) and parameters is None:
        raise HarmonicError("correlation: a matrix needs an explicit parameters list (its order)")
    sample = xr.DataArray(np.arange(samples), dims="sample", name="sample")
    per_model, factors, order = [], [], []
    for mod in models:
        vid = mod.id or mod.name
        base = {**mod.parameters(), "force": force}
        names = [n for n in (parameters or body_parameters(mod)) if n in base]
        if correlation is not None and np.ndim(correlation) and len(names) != len(parameters):
            raise HarmonicError(f"correlation: variant {vid!r} lacks some of the parameters of the matrix")
        cv = np.array([_cv_of(n, spread) for n in names])
        x = draw_factors(samples, cv, rng=_rng(seed, vid), distribution=distribution, correlation=correlation)
        vals = {}
        for i, name in enumerate(names):
            v = base[name] * x[:, i]
            check_parameter_values(name, v, field="montecarlo")
            vals[name] = xr.DataArray(v, dims="sample")
        per_model.append(vals)
        factors.append(dict(zip(names, x.T)))
        order.extend(names)
    ds = run_study(models, per_model, f, force=force, tool_mass=tool_mass, window=window, chunks=chunks,
                   progress=progress)
    pnames = order_parameters(order)
    fac = np.full((len(models), samples, len(pnames)), np.nan)
    for v, d in enumerate(factors):
        for name, x in d.items():
            fac[v, :, pnames.index(name)] = x
    ds = ds.assign_coords(sample=sample, parameter=("parameter", pnames, {"long_name": "Model parameter"}))
    ds["factor"] = (("variant", "sample", "parameter"), fac,
                    {"long_name": "Drawn factor p / p0 of the parameter", "units": "1"})
    drop_varied_attrs(ds, set(order))
    ds.attrs.update({
        "study": "montecarlo", "seed": str(seed), "samples": samples, "distribution": distribution,
        "spread": repr(dict(spread)) if isinstance(spread, Mapping) else float(spread),
        "correlation": "none" if correlation is None else repr(np.asarray(correlation).tolist()),
        "draws": "independent per variant: SeedSequence(seed, spawn_key=(crc32(variant),))",
    })
    return ds


def _segment_shares(share: xr.DataArray, segment: xr.DataArray) -> xr.DataArray:
    """Shares summed per body segment (eq. 4.9; Dong's z3 + z4 make the hand-tool point)."""
    seg = xr.DataArray(list(SEGMENTS), dims="segment", attrs={"long_name": "Body segment"})
    parts = [share.where(segment == s).sum("point", min_count=1) for s in SEGMENTS]
    return xr.concat(parts, dim=seg)


def montecarlo_summary(ds: xr.Dataset, *, quantiles: Sequence[float] = (0.05, 0.5, 0.95),
                       reference: str = REFERENCE) -> xr.Dataset:
    """Quantiles of the total power and of the segment shares, and the Table 5 error distribution.

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`montecarlo` (dims variant, sample, frequency, point).
    quantiles : sequence of float, keyword-only
        Levels in [0, 1] (default: the median and the 90 % band).
    reference : str, keyword-only
        The reference variant; it must be in ``ds`` (drawn with the same spread).

    Returns
    -------
    xarray.Dataset
        - ``total`` (quantile, variant, frequency) [W],
        - ``segment_share`` (quantile, variant, frequency, segment) [%],
        - ``ig`` (variant, sample, frequency) [%]: 100 total / reference total, per
          sample (independent draws of the variant and of the reference),
        - ``relative_error`` (variant, sample, frequency) [%]: ``|IG - 100|`` (Table 5),
        - ``relative_error_quantile`` (quantile, variant, frequency) [%],
        - ``closest`` (variant, frequency) [%]: how often each non-reference
          variant has the smallest relative error at that frequency,
        - ``closest_all`` (variant) [%]: how often it is the closest at every
          frequency at once, and ``closest_mean`` (variant) [%]: how often its error
          averaged over the frequencies is the smallest.

    Examples
    --------
    >>> from harmonic.montecarlo import montecarlo
    >>> ds = montecarlo(["iso10068-z", "dong2007-v2", "dong2007-v3"], [16.0], samples=200, seed=3)
    >>> s = montecarlo_summary(ds)
    >>> float(s.closest.sum("variant").item())
    100.0
    """
    if "sample" not in ds.dims or "total" not in ds:
        raise HarmonicError("montecarlo_summary needs a Dataset from harmonic.montecarlo (with a sample dim)")
    if reference not in ds.variant.values:
        raise HarmonicError(f"reference: {reference!r} is not among the variants "
                            f"({', '.join(map(str, ds.variant.values))}); include it so it is drawn with the same spread")
    q = [float(x) for x in quantiles]
    if not all(0.0 <= x <= 1.0 for x in q):
        raise HarmonicError(f"quantiles must be in [0, 1], got {list(quantiles)!r}")
    total = ds.total.compute()
    share = ds.share.compute()
    others = [v for v in ds.variant.values if v != reference]
    ig = 100.0 * total / total.sel(variant=reference, drop=True)
    err = np.abs(ig - 100.0)
    out = xr.Dataset(coords={"quantile": ("quantile", q, {"long_name": "Quantile level"})})
    out["total"] = total.quantile(q, "sample").assign_attrs(
        long_name="Quantile of the total RMS power", units="W")
    out["segment_share"] = _segment_shares(share, ds.segment).quantile(q, "sample").transpose(
        "quantile", "variant", "frequency", "segment").assign_attrs(
        long_name="Quantile of the share of the total power on the body segment (eq. 4.9)", units="%")
    out["ig"] = ig.assign_attrs(long_name="Total power relative to the reference, per sample (eq. 4.8)", units="%")
    out["relative_error"] = err.assign_attrs(long_name="Relative error |IG - 100 %| per sample (Table 5)",
                                             units="%")
    out["relative_error_quantile"] = err.quantile(q, "sample").assign_attrs(
        long_name="Quantile of the relative error |IG - 100 %| (Table 5)", units="%")
    if others:
        e = err.sel(variant=others)
        best = e.argmin("variant")                                       # (sample, frequency)
        idx = xr.DataArray(np.arange(len(others)), dims="variant", coords={"variant": others})
        hit = best == idx
        out["closest"] = (100.0 * hit.mean("sample")).assign_attrs(
            long_name="How often the variant is the closest to the reference (smallest |IG - 100|)", units="%")
        out["closest_all"] = (100.0 * hit.all("frequency").mean("sample")).assign_attrs(
            long_name="How often the variant is the closest at every frequency at once", units="%")
        mean_best = e.mean("frequency").argmin("variant")
        out["closest_mean"] = (100.0 * (mean_best == idx).mean("sample")).assign_attrs(
            long_name="How often the variant has the smallest error averaged over the frequencies", units="%")
    out.attrs = {**ds.attrs, "reference": reference}
    return out
