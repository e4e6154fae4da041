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
import warnings
import zlib
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
import xarray as xr

from ._version import __version__
from .catalog import REFERENCE
from .errors import HarmonicError
from .limits import check_memory
from .model import SEGMENTS, Model
from .study import _resolve, _scalar, check_parameter_values, drop_varied_attrs, order_parameters
from .sweep import PAPER_FREQUENCIES, check_frequency

__all__ = ["DISTRIBUTIONS", "body_parameters", "draw_factors", "montecarlo", "montecarlo_summary", "montecarlo_stats",
           "BUDGET"]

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


def _draw(variants, frequency, *, samples, spread, seed, distribution, correlation, parameters, force, tool_mass,
          per_sample=None):
    """Check the Monte Carlo inputs and draw: ``(models, f, seed, force, tool_mass, draws)``.

    ``per_sample(models, f)``: bytes the caller keeps per sample besides the draws;
    the total is sized (:func:`harmonic.limits.check_memory`) before anything is drawn.

    ``draws`` holds, per model, ``(values, factors)``: dicts of parameter name to
    (S,) arrays, the drawn values and the factors (see :func:`montecarlo`).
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
    width = sum(len(parameters or body_parameters(mod)) for mod in models)
    extra = per_sample(models, f) if per_sample is not None else 0.0
    check_memory(float(samples) * (3 * 8 * width + extra),
                 what=f"the Monte Carlo study ({len(models)} variants x {samples} samples x {f.size} frequencies)",
                 hint="fewer samples or frequencies (montecarlo_stats keeps one frequency block at a time)")
    draws = []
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
            vals[name] = v
        draws.append((vals, dict(zip(names, x.T))))
    return models, f, seed, force, tool_mass, draws


def montecarlo(variants="all", frequency: Iterable[float] | float = PAPER_FREQUENCIES, *, samples: int,
               spread: float | Mapping[str, float] = 0.15, seed: int | None = None,
               distribution: str = "lognormal", correlation=None, parameters: Sequence[str] | None = None,
               window: float | None = None, force: float | None = None, tool_mass: float = 6.0,
               chunks=None, progress=None, acceleration: float | None = None,
               quantity: str | Sequence[str] = "powers", excitation=None) -> xr.Dataset:
    """Any biodynamic quantity over a random sample of body parameters, in one vectorised call.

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
    window, force, tool_mass, chunks : keyword-only
        As in :func:`harmonic.study.study` (``force``: the sine force's peak
        amplitude [N], None: 200 N unless ``acceleration``).
    acceleration : float or None, keyword-only
        Prescribed peak acceleration amplitude of the drive point [m/s^2] instead of
        ``force``, as in :func:`harmonic.study.study`: every sample's unit-force
        result is rescaled per frequency (:func:`harmonic.sweep.at_acceleration`).
    progress : callable, keyword-only
        As in :func:`harmonic.study.study`: ``progress(k)`` after each block, ``k``
        the points just done (samples x frequencies), summing to
        ``variants x samples x frequencies``.
    quantity, excitation : keyword-only
        As in :func:`harmonic.study.study`: the paper's powers (default), or any of
        ``"input_power"``, ``"absorbed"``, ``"a_hw"``, ``"a_rms"``, ``"impedance"``,
        ``"apparent_mass"``, ``"transmissibility"`` (a list for several); a
        :class:`~harmonic.excitation.Sine` (batched) or another excitation of
        :func:`harmonic.respond` instead of ``force``/``acceleration``/``frequency``.

    Returns
    -------
    xarray.Dataset
        The variables of the quantities (by default those of :func:`harmonic.sweep`)
        with dims ``(variant, sample, frequency, ...)``, plus ``factor`` (variant, sample, parameter): the drawn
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
    from .study import _from_excitation, check_respond, run_respond, run_study
    from .studyquantities import check_quantity
    from .sweep import at_acceleration, excitation as check_excitation

    quantities = check_quantity(quantity)
    through = None                                      # an excitation computed through harmonic.respond
    if excitation is not None:
        got = _from_excitation(excitation, frequency, force, acceleration, {})
        if got is None:
            through = excitation
        else:
            frequency, force, acceleration = got
    force, acceleration = check_excitation(force, acceleration)
    if window is not None and quantities != ("powers",) and through is None:
        from .excitation import Sine

        through = Sine(check_frequency(frequency), force if acceleration is None else acceleration,
                       "force" if acceleration is None else "acceleration")
    if through is not None:
        check_respond(through, quantities, window=window, chunks=chunks, varied=list(parameters or ()))
    rescale = acceleration is not None and quantities == ("powers",) and through is None
    if acceleration is not None:
        force = 1.0                                     # the unit-force samples (rescaled at the end for powers)
    models, f, seed, force, tool_mass, draws = _draw(variants, frequency, samples=samples, spread=spread, seed=seed,
                                                     distribution=distribution, correlation=correlation,
                                                     parameters=parameters, force=force, tool_mass=tool_mass,
                                                     per_sample=lambda ms, f: _result_bytes(ms, f))
    samples = int(samples)
    sample = xr.DataArray(np.arange(samples), dims="sample", name="sample")
    per_model = [{name: xr.DataArray(v, dims="sample") for name, v in vals.items()} for vals, _ in draws]
    factors = [fac for _, fac in draws]
    order = [name for vals, _ in draws for name in vals]
    if through is not None:
        ds = run_respond(models, per_model, through, window=window, quantities=quantities, progress=progress)
    else:
        ds = run_study(models, per_model, f, force=force, tool_mass=tool_mass, window=window, chunks=chunks,
                       progress=progress, quantities=quantities, acceleration=None if rescale else acceleration)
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
        "study": "montecarlo", "kind": "montecarlo", "seed": str(seed), "samples": samples, "distribution": distribution,
        "spread": repr(dict(spread)) if isinstance(spread, Mapping) else float(spread),
        "correlation": "none" if correlation is None else repr(np.asarray(correlation).tolist()),
        "draws": "independent per variant: SeedSequence(seed, spawn_key=(crc32(variant),))",
    })
    return at_acceleration(ds, acceleration) if rescale else ds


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
    out["segment_share"] = _segment_shares(share, ds.point_segment).quantile(q, "sample").transpose(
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


#: Bytes of per-sample results one block of work may hold (see :func:`montecarlo_stats`).
BUDGET = 1 << 28


def montecarlo_stats(variants="all", frequency: Iterable[float] | float = PAPER_FREQUENCIES, *, samples: int,
                     spread: float | Mapping[str, float] = 0.15, seed: int | None = None,
                     distribution: str = "lognormal", correlation=None, parameters: Sequence[str] | None = None,
                     window: float | None = None, force: float = 200.0, tool_mass: float = 6.0,
                     quantiles: Sequence[float] = (0.05, 0.5, 0.95), reference: str | None = REFERENCE,
                     budget: int = BUDGET, parallel: bool = False, progress=None,
                     quantity: str | Sequence[str] = "powers", acceleration: float | None = None,
                     excitation=None) -> xr.Dataset:
    """The statistics of :func:`montecarlo_summary` computed block by block, without holding all samples.

    The same draws as :func:`montecarlo` (same arguments, same seed), but the
    per-sample results are never gathered: the frequencies are cut into blocks,
    and each block is computed for all samples (in sample chunks) and reduced at
    once. Quantiles over the samples are exact (all samples of a frequency are
    in one block); the mean and standard deviation are those of the block; the
    "closest at every frequency" and "closest on average" counts accumulate a
    per-sample flag and sum over the blocks. Memory: the draws (samples x
    parameters x 8 bytes per variant), one block's per-sample totals, shares and
    errors (about ``budget`` bytes) and one sample chunk's full results.

    Parameters
    ----------
    variants, frequency, samples, spread, seed, distribution, correlation, parameters, window, force, tool_mass
        As in :func:`montecarlo`.
    quantiles : sequence of float, keyword-only
        Levels in [0, 1].
    reference : str or None, keyword-only
        The reference variant of the Table 5 error and the ``closest`` counts (as
        :func:`montecarlo_summary`); None, or a reference not among the
        variants, computes the totals and shares only.
    budget : int, keyword-only
        Bytes of per-sample results per block (sets the block sizes).
    parallel : bool, keyword-only
        Run the blocks as dask tasks (``dask.delayed``) on the current scheduler,
        e.g. a ``distributed.Client``: each worker computes and reduces its
        blocks, only the statistics travel back. Needs dask.
    progress : callable, keyword-only
        Called as ``progress(k)`` with the points done (in-process runs).
    quantity, acceleration, excitation : keyword-only
        As in :func:`montecarlo` (steady state under a sine; the excitation a
        :class:`~harmonic.excitation.Sine`). Each real quantity's variable ``X`` gets
        ``X_mean``, ``X_std`` (variant, frequency, ...) and ``X`` (quantile, variant,
        frequency, ...) with the units of ``X``; the statistics of the powers (below)
        are kept where ``"powers"`` is asked for (the default).

    Returns
    -------
    xarray.Dataset
        ``total_mean``, ``total_std`` (variant, frequency) [W]; ``total``
        (quantile, variant, frequency) [W]; ``segment_share`` (quantile, variant,
        frequency, segment) [%]; with a reference: ``relative_error_quantile``
        (quantile, variant, frequency) [%], ``closest`` (variant, frequency),
        ``closest_all`` and ``closest_mean`` (variant) [%]. Equal to the same
        variables of ``montecarlo_summary(montecarlo(...))``.

    Examples
    --------
    >>> s = montecarlo_stats("all", [16, 30, 60, 90], samples=1000, spread=0.15, seed=2015)
    >>> full = montecarlo_summary(montecarlo("all", [16, 30, 60, 90], samples=1000, spread=0.15, seed=2015))
    >>> same = lambda a, b: np.allclose(a.values, b.transpose(*a.dims).values, rtol=1e-12, atol=0, equal_nan=True)
    >>> same(s.total, full.total), same(s.closest, full.closest), same(s.segment_share, full.segment_share)
    (True, True, True)

    (Equal to rounding: the blocks' sums run in another order, and bit for bit only on some CPUs.)
    """
    from .studyquantities import COMPLEX, POWERS, check_quantity, variables_of

    quantities = check_quantity(quantity)
    if excitation is not None:
        from .study import sine_only

        frequency, force, acceleration = sine_only(excitation, frequency, None, acceleration,
                                                   who="montecarlo_stats (montecarlo takes every excitation)")
        force = 200.0 if force is None else force
    extra = tuple(v for v in variables_of(quantities) if v not in POWERS and v != "force_amplitude")
    if any(v in COMPLEX for v in extra):
        raise HarmonicError(f"quantity: quantiles of the complex {next(v for v in extra if v in COMPLEX)!r} are "
                            "not defined; use montecarlo and take abs() or the phase")
    plain = acceleration is None and quantities == ("powers",)       # the paper's powers under a force
    if not plain and window is not None:
        raise HarmonicError("window: montecarlo_stats computes a window from rest for the paper's powers under a "
                            "force only")
    if acceleration is not None:
        from .sweep import excitation as check_excitation

        acceleration = check_excitation(None, acceleration)[1]
    models, f, seed, force, tool_mass, draws = _draw(variants, frequency, samples=samples, spread=spread, seed=seed,
                                                     distribution=distribution, correlation=correlation,
                                                     parameters=parameters, force=force, tool_mass=tool_mass,
                                                     per_sample=lambda ms, f: len(ms) * 8 * (len(SEGMENTS) + 4))
    q = [float(x) for x in quantiles]
    if not all(0.0 <= x <= 1.0 for x in q):
        raise HarmonicError(f"quantiles must be in [0, 1], got {list(quantiles)!r}")
    ids = [m.id or m.name for m in models]
    ref = ids.index(reference) if reference in ids else None
    S, V, F = int(samples), len(models), f.size
    nmax = max(m.n for m in models)
    # per block: totals, 3 segment shares and the error of every sample and variant, plus one chunk's results
    per_f = V * S * 8 * (len(SEGMENTS) + 3)
    fb = int(max(1, min(F, budget // per_f)))
    sc = int(max(1, min(S, budget // max(1, fb * nmax * 72))))
    engines = tuple(_engine_of(model, vals, f, force, S) for model, (vals, _) in zip(models, draws))
    job = _StatsJob(tuple(models), tuple(vals for vals, _ in draws), force, window, nmax, ref, tuple(q), sc, engines,
                    powers="powers" in quantities, extra=extra, acceleration=None if plain else acceleration,
                    plain=plain)
    blocks = [f[lo:lo + fb] for lo in range(0, F, fb)]
    if parallel:
        from .parallel import require_dask

        dask = require_dask("parallel")
        djob = dask.delayed(job, pure=True)            # one graph key: the draws travel once per worker
        parts = dask.compute(*[djob(fblock) for fblock in blocks])
    else:
        parts = []
        for fblock in blocks:
            parts.append(job(fblock))
            if progress is not None:
                progress(V * S * fblock.size)
    ds = _stats_dataset(parts, models, f, q, ref, S, powers="powers" in quantities, extra=extra)
    ds.attrs.update(_excitation_attrs(force if acceleration is None else None, acceleration, tool_mass),
                    quantities=", ".join(quantities), harmonic_version=__version__,
                    measure="steady" if window is None else "window")
    return ds


def _excitation_attrs(force, acceleration, tool_mass) -> dict:
    """The excitation and tool-mass attrs of the data contract."""
    from .studyquantities import excitation_attrs

    return {**excitation_attrs(force, acceleration), "tool_mass": tool_mass, "tool_mass_units": "kg"}


def _result_bytes(models, f) -> float:
    """Bytes of :func:`montecarlo`'s result per sample (:data:`harmonic.study.POINT_BYTES` per point)."""
    from .study import POINT_BYTES

    return float(len(models) * f.size * max(m.n for m in models) * POINT_BYTES)


def _engine_of(model: Model, vals: dict, f: np.ndarray, force: float, samples: int) -> str:
    """The steady kernel of the whole run (all samples x frequencies), chosen once: every chunk computed alike."""
    from .engine.steady import engine_for
    from .studyquantities import assemble_sets as _assemble

    names = tuple(vals)
    m, C, K, f0 = _assemble(model, names, force, [vals[k][:1] for k in names])
    fvec = np.zeros((1, model.n))
    fvec[0, model.drive_index] = f0[0]
    return engine_for(m, C, K, 2.0 * np.pi * f, fvec, lanes=samples * f.size)


def _quantile(x: np.ndarray, q) -> np.ndarray:
    """Quantiles over the last axis as xarray's ``quantile`` (NaN skipped); ``x`` is overwritten (partitioned).

    ``np.nanquantile`` works slice by slice; slices without NaN give the same numbers
    by ``np.quantile`` (the same linear interpolation), so only NaN-holding slices
    (a segment a variant lacks) take the slow path. The samples are the last,
    contiguous axis and the slices are partitioned in place, in pieces over the
    kernel's threads (numpy's partition releases the GIL).
    """
    from .engine.compiled import _pool, threads

    nan = np.isnan(x).any(axis=-1)                      # (...): slices with a NaN
    with warnings.catch_warnings():                     # all-NaN slices (padding) stay NaN, silently
        warnings.simplefilter("ignore", RuntimeWarning)
        saved = np.nanquantile(x[nan], q, axis=-1) if nan.any() else None
    out = np.empty((len(q),) + x.shape[:-1])
    flat, res = x.reshape(-1, x.shape[-1]), out.reshape(len(q), -1)
    nt = max(1, min(threads(), flat.shape[0], x.size // _QUANTILE_SPLIT))
    cuts = [flat.shape[0] * t // nt for t in range(nt + 1)]

    def work(t):
        a, b = cuts[t], cuts[t + 1]
        res[:, a:b] = np.quantile(flat[a:b], q, axis=-1, overwrite_input=True)

    futures = [_pool(nt - 1).submit(work, t) for t in range(1, nt)] if nt > 1 else []
    work(0)
    for fut in futures:
        fut.result()
    if saved is not None:
        out[:, nan] = saved
    return out


#: Values per extra thread of :func:`_quantile`.
_QUANTILE_SPLIT = 1 << 20


class _StatsJob:
    """One frequency block of :func:`montecarlo_stats`, picklable for dask workers: ``job(frequencies) -> dict``."""

    def __init__(self, models, values, force, window, points, ref, quantiles, chunk, engines, *, powers=True,
                 extra=(), acceleration=None, plain=True):
        self.models, self.values, self.force, self.window = models, values, force, window
        self.points, self.ref, self.quantiles, self.chunk, self.engines = points, ref, quantiles, chunk, engines
        self.powers, self.extra, self.acceleration, self.plain = powers, tuple(extra), acceleration, plain
        self.sizes = {"point": points, "element": max(len(m.elements) for m in models), "segment": len(SEGMENTS)}

    def __call__(self, fblock: np.ndarray) -> dict:
        from .study import _kernel

        from .studyquantities import CORE

        V, Fb = len(self.models), fblock.size
        S = next(iter(self.values[0].values())).size if self.values[0] else 1
        ext = {var: np.empty((V, Fb, *((self.sizes[CORE[var]],) if CORE[var] else ()), S)) for var in self.extra}
        tot = np.empty((V, Fb, S))                     # samples last: contiguous for the quantiles
        seg = np.empty((V, Fb, len(SEGMENTS), S))
        for v, (model, vals) in enumerate(zip(self.models, self.values)):
            names = tuple(vals)
            masks = [[j for j, p in enumerate(model.points) if p.segment == s] for s in SEGMENTS]
            for i, mask in enumerate(masks):
                if not mask:
                    seg[v, :, i] = np.nan
            buffers = _buffers(min(S, self.chunk), self.points, Fb)     # reused: no fresh pages per chunk
            for lo in range(0, S, self.chunk):
                hi = min(S, lo + self.chunk)
                arrays = [vals[k][lo:hi, None] for k in names]
                if self.plain:
                    res = dict(zip(("inertia", "loss", "elasticity", "share", "displacement", "total"),
                                   _kernel(*arrays, fblock[None, :], model=model, names=names, force=self.force,
                                           window=self.window, points=self.points, engine=self.engines[v],
                                           out={k: b[:hi - lo] for k, b in buffers.items()})))
                else:
                    res = self._quantities(model, names, arrays, fblock, self.engines[v])
                for var in self.extra:                 # samples last: (Fb, *core, chunk)
                    ext[var][v, ..., lo:hi] = np.moveaxis(res[var], 0, -1)
                if not self.powers:
                    continue
                tot[v, :, lo:hi] = res["total"].T
                share = res["share"]                   # (samples, Fb, points), point-major memory
                for i, mask in enumerate(masks):
                    if mask:
                        acc = share[..., mask[0]].copy()
                        for j in mask[1:]:
                            acc += share[..., j]
                        seg[v, :, i, lo:hi] = acc.T
        q = list(self.quantiles)
        out = {}
        for var, x in ext.items():
            out[f"{var}:mean"], out[f"{var}:std"] = x.mean(axis=-1), x.std(axis=-1)
            out[f"{var}:quantile"] = _quantile(x, q)
        if not self.powers:
            return out
        out |= {"mean": tot.mean(axis=-1), "std": tot.std(axis=-1)}
        if self.ref is not None:
            err = np.abs(100.0 * tot / tot[self.ref] - 100.0)          # (V, Fb, S)
            others = [v for v in range(V) if v != self.ref]
            if others:
                best = np.argmin(err[others], axis=0)                     # (Fb, S)
                hit = best[None] == np.arange(len(others))[:, None, None]  # (V-1, Fb, S)
                out["hits"] = hit.sum(axis=2)                              # (V-1, Fb)
                out["all"] = hit.all(axis=1)                               # (V-1, S): closest at every f here
                out["err_sum"] = err[others].sum(axis=1)                   # (V-1, S)
            out["error"] = _quantile(err, q)
        out["total"], out["segment"] = _quantile(tot, q), _quantile(seg, q)
        return out


    def _quantities(self, model, names, arrays, fblock, engine) -> dict:
        """One sample chunk's variables through :func:`harmonic.studyquantities.quantity_kernel` (a sine)."""
        from .studyquantities import quantity_kernel, variables_of

        wanted = (*(("total", "share") if self.powers else ()), *self.extra)
        variables = tuple(v for v in variables_of(("powers",) if self.powers else ()) if v in wanted) + self.extra
        got = quantity_kernel(*arrays, fblock[None, :], model=model, names=names, force=self.force,
                              acceleration=self.acceleration, variables=variables, sizes=self.sizes, engine=engine)
        return dict(zip(variables, got))


def _buffers(G: int, points: int, F: int) -> dict:
    """Point-major result arrays of one sample chunk, ``(G, points, F)`` and the total ``(G, F)``, for
    :func:`harmonic.study._kernel`'s ``out``."""
    return {k: np.empty((G, points, F), dtype=complex if k == "displacement" else float)
            for k in ("inertia", "loss", "elasticity", "share", "displacement")} | {"total": np.empty((G, F))}


def _stats_dataset(parts, models, f, q, ref, S, *, powers: bool = True, extra=()) -> xr.Dataset:
    """Combine the blocks of :func:`montecarlo_stats` into its Dataset."""
    ids = [m.id or m.name for m in models]
    coords = {"quantile": ("quantile", q, {"long_name": "Quantile level"}),
              "variant": ("variant", ids, {"long_name": "Model variant"}),
              "frequency": ("frequency", f, {"long_name": "Excitation frequency", "units": "Hz"}),
              "segment": ("segment", list(SEGMENTS), {"long_name": "Body segment"})}
    data = _extra_stats(parts, extra)
    if any(CORE_OF(v) == "element" for v in extra):
        coords["element"] = ("element", np.arange(1, max(len(m.elements) for m in models) + 1),
                             {"long_name": "Element (1-based, model-file order)"})
    if not powers:
        ds = xr.Dataset(data, coords=coords)
        ds.attrs = {"study": "montecarlo statistics", "kind": "montecarlo", "samples": S, "reference": ""}
        return ds
    axis = {"mean": 1, "std": 1, "total": 2, "segment": 2}        # the frequency axis of each part
    cat = {k: np.concatenate([p[k] for p in parts], axis=a) for k, a in axis.items()}
    data |= {
        "total_mean": (("variant", "frequency"), cat["mean"], {"long_name": "Mean total RMS power", "units": "W"}),
        "total_std": (("variant", "frequency"), cat["std"],
                      {"long_name": "Standard deviation of the total RMS power", "units": "W"}),
        "total": (("quantile", "variant", "frequency"), cat["total"],
                  {"long_name": "Quantile of the total RMS power", "units": "W"}),
        "segment_share": (("quantile", "variant", "frequency", "segment"), cat["segment"],
                          {"long_name": "Quantile of the share of the total power on the body segment (eq. 4.9)",
                           "units": "%"}),
    }
    if ref is not None:
        data["relative_error_quantile"] = (("quantile", "variant", "frequency"),
                                           np.concatenate([p["error"] for p in parts], axis=2),
                                           {"long_name": "Quantile of the relative error |IG - 100 %| (Table 5)",
                                            "units": "%"})
    ds = xr.Dataset(data, coords=coords)
    if ref is not None and "hits" in parts[0]:
        others = [v for i, v in enumerate(ids) if i != ref]
        hits = np.concatenate([p["hits"] for p in parts], axis=1)
        every = np.logical_and.reduce([p["all"] for p in parts])
        mean_best = np.argmin(sum(p["err_sum"] for p in parts), axis=0)
        sub = {"variant": others}
        ds["closest"] = xr.DataArray(100.0 * (hits / S), dims=("variant", "frequency"), coords=sub).assign_attrs(
            long_name="How often the variant is the closest to the reference (smallest |IG - 100|)", units="%")
        ds["closest_all"] = xr.DataArray(100.0 * every.mean(axis=1), dims="variant", coords=sub).assign_attrs(
            long_name="How often the variant is the closest at every frequency at once", units="%")
        ds["closest_mean"] = xr.DataArray(
            100.0 * (mean_best[None] == np.arange(len(others))[:, None]).mean(axis=1), dims="variant",
            coords=sub).assign_attrs(
            long_name="How often the variant has the smallest error averaged over the frequencies", units="%")
    ds.attrs = {"study": "montecarlo statistics", "kind": "montecarlo", "samples": S,
                "reference": ids[ref] if ref is not None else ""}
    return ds


def CORE_OF(var: str):  # noqa: N802 (a table lookup)
    from .studyquantities import CORE

    return CORE[var]


def _extra_stats(parts, extra) -> dict:
    """``X_mean``, ``X_std`` and the quantiles ``X`` of every extra variable (the attrs of :func:`harmonic.study`)."""
    from .responses import _VARS
    from .studyquantities import RESPOND_ATTRS

    data = {}
    for var in extra:
        attrs = RESPOND_ATTRS[var] if var in RESPOND_ATTRS else {"long_name": _VARS[var][1], "units": _VARS[var][2]}
        core = (CORE_OF(var),) if CORE_OF(var) else ()
        mean = np.concatenate([p[f"{var}:mean"] for p in parts], axis=1)
        std = np.concatenate([p[f"{var}:std"] for p in parts], axis=1)
        qs = np.concatenate([p[f"{var}:quantile"] for p in parts], axis=2)
        data[f"{var}_mean"] = (("variant", "frequency", *core), mean,
                               {"long_name": f"Mean over the samples: {attrs['long_name']}", "units": attrs["units"]})
        data[f"{var}_std"] = (("variant", "frequency", *core), std,
                              {"long_name": f"Standard deviation over the samples: {attrs['long_name']}",
                               "units": attrs["units"]})
        data[var] = (("quantile", "variant", "frequency", *core), qs,
                     {"long_name": f"Quantile over the samples: {attrs['long_name']}", "units": attrs["units"]})
    return data
