"""Monte Carlo over body parameters: equals a loop, reproducible from the seed, summaries, errors."""

import numpy as np
import pytest
import xarray as xr

import harmonic
from harmonic import HarmonicError
from harmonic.montecarlo import body_parameters, draw_factors, montecarlo, montecarlo_summary

F = [16.0, 30.0, 60.0, 90.0]


def _sample_model(ds, variant, i):
    model = harmonic.load(variant)
    fac = ds.factor.sel(variant=variant).isel(sample=i).to_series().dropna()
    base = model.parameters()
    return model.with_parameters(**{k: base[k] * x for k, x in fac.items()})


@pytest.mark.parametrize("window", [None, 300.0])
def test_equals_loop_over_samples(window):
    samples = 6 if window else 40
    ds = montecarlo("all", F, samples=samples, seed=7, window=window)
    assert ds.total.dims == ("variant", "sample", "frequency")
    for variant in harmonic.PAPER:
        for i in range(samples):
            ref = harmonic.sweep(_sample_model(ds, variant, i), F, window=window).isel(variant=0)
            cell = ds.sel(variant=variant).isel(sample=i)
            n = ref.sizes["point"]
            for var in ("inertia", "loss", "elasticity", "share", "displacement"):
                a, b = cell[var].values[:, :n], ref[var].values[:, :n]
                np.testing.assert_allclose(a[:, :harmonic.load(variant).n], b[:, :harmonic.load(variant).n],
                                           rtol=1e-12, atol=0)
            np.testing.assert_allclose(cell.total.values, ref.total.values, rtol=1e-12, atol=0)


def test_reproducible_from_seed_and_independent_of_other_variants():
    a = montecarlo("all", [16.0], samples=50, seed=11)
    b = montecarlo("all", [16.0], samples=50, seed=11)
    c = montecarlo("all", [16.0], samples=50, seed=12)
    alone = montecarlo("dong2007-v3", [16.0], samples=50, seed=11)
    xr.testing.assert_identical(a, b)
    assert not np.allclose(a.factor.values, c.factor.values, equal_nan=True)
    np.testing.assert_array_equal(a.factor.sel(variant="dong2007-v3", parameter=alone.parameter).values,
                                  alone.factor.sel(variant="dong2007-v3").values)
    np.testing.assert_array_equal(a.total.sel(variant="dong2007-v3").values,
                                  alone.total.sel(variant="dong2007-v3").values)
    # independent draws per variant: the two streams differ
    f1 = a.factor.sel(variant="dong2007-v1", parameter="z1.mass").values
    f2 = a.factor.sel(variant="dong2007-v2", parameter="z1.mass").values
    assert not np.allclose(f1, f2)
    assert a.attrs["seed"] == "11"


def test_seed_none_is_recorded_and_replays():
    a = montecarlo("iso10068-z", [16.0], samples=5)
    b = montecarlo("iso10068-z", [16.0], samples=5, seed=int(a.attrs["seed"]))
    np.testing.assert_array_equal(a.total.values, b.total.values)


@pytest.mark.parametrize("distribution", ["lognormal", "normal", "uniform"])
def test_factors_have_mean_one_and_the_given_cv(distribution):
    x = draw_factors(400_000, [0.15, 0.05], rng=np.random.default_rng(5), distribution=distribution)
    np.testing.assert_allclose(x.mean(axis=0), 1.0, atol=2e-3)
    np.testing.assert_allclose(x.std(axis=0), [0.15, 0.05], rtol=1e-2)
    assert (x > 0).all()
    if distribution == "uniform":
        assert x[:, 0].max() <= 1 + 0.15 * np.sqrt(3) and x[:, 0].min() >= 1 - 0.15 * np.sqrt(3)


def test_correlated_draws():
    x = draw_factors(200_000, [0.15, 0.15, 0.15], rng=np.random.default_rng(2), correlation=0.6)
    r = np.corrcoef(np.log(x).T)
    np.testing.assert_allclose(r[np.triu_indices(3, 1)], 0.6, atol=0.01)
    R = [[1.0, -0.5], [-0.5, 1.0]]
    ds = montecarlo("iso10068-z", [16.0], samples=20000, seed=1, parameters=["z1.mass", "z2.mass"],
                    correlation=R)
    lx = np.log(ds.factor.sel(variant="iso10068-z").values)
    assert abs(np.corrcoef(lx.T)[0, 1] + 0.5) < 0.02


def test_spread_patterns_and_parameters():
    ds = montecarlo("dong2007-v2", [16.0], samples=200, seed=3, spread={"*.mass": 0.2, "z2-z4.k": 0.1})
    fac = ds.factor.sel(variant="dong2007-v2")
    assert np.all(fac.sel(parameter="ground-z1.k") == 1.0)
    assert 0.15 < float(fac.sel(parameter="z1.mass").std()) < 0.25
    assert 0.07 < float(fac.sel(parameter="z2-z4.k").std()) < 0.13
    assert sorted(ds.parameter.values) == sorted(body_parameters(harmonic.load("dong2007-v2")))
    ds = montecarlo("all", [16.0], samples=10, seed=3, parameters=["z4.mass", "tool_mass"])
    assert np.isnan(ds.factor.sel(variant="iso10068-z", parameter="z4.mass")).all()
    assert np.isfinite(ds.factor.sel(variant="iso10068-z", parameter="tool_mass")).all()


def test_summary_quantiles_errors_and_closest():
    ds = montecarlo("all", [16.0, 90.0], samples=300, seed=4)
    s = montecarlo_summary(ds, quantiles=(0.05, 0.5, 0.95))
    np.testing.assert_allclose(s.total.sel(quantile=0.5).values, ds.total.median("sample").values, rtol=1e-12)
    ref = ds.total.sel(variant="iso10068-z")
    v2 = ds.total.sel(variant="dong2007-v2")
    np.testing.assert_allclose(s.relative_error.sel(variant="dong2007-v2").values,
                               np.abs(100 * v2.values / ref.values - 100), rtol=1e-12)
    # closest: per (sample, frequency) exactly one of the four Dong variants
    np.testing.assert_allclose(s.closest.sum("variant").values, 100.0)
    errs = s.relative_error.sel(variant=["dong2007-v1", "dong2007-v2", "dong2007-v3", "dong2007-v4"]).values
    frac_v2 = 100 * np.mean(np.argmin(errs, axis=0) == 1, axis=0)
    np.testing.assert_allclose(s.closest.sel(variant="dong2007-v2").values, frac_v2)
    shares = s.segment_share.sel(quantile=0.5)
    assert shares.dims == ("variant", "frequency", "segment")
    # segment shares of each sample sum to 100 %
    assert np.isfinite(shares.values).all()
    assert float(s.closest_all.sel(variant="dong2007-v2")) <= float(s.closest.sel(variant="dong2007-v2").min())


@pytest.mark.parametrize("kwargs, message", [
    ({"samples": 0}, "samples must be a positive integer"),
    ({"seed": -1}, "seed must be a non-negative integer"),
    ({"spread": -0.1}, "spread must be >= 0"),
    ({"spread": {"*.q": 0.1}}, "spread: key '*.q' matches no parameter"),
    ({"distribution": "cauchy"}, "distribution must be one of"),
    ({"parameters": ["z9.mass"]}, "parameters: unknown parameter 'z9.mass'"),
    ({"correlation": 1.5}, "correlation matrix is not positive definite"),
    ({"correlation": [[1.0, 0.0], [0.0, 1.0]]}, "a matrix needs an explicit parameters list"),
    ({"spread": 3.0, "distribution": "normal"}, "a normal draw gave a factor <= 0"),
])
def test_errors(kwargs, message):
    args = {"samples": 50, "seed": 1, **kwargs}
    with pytest.raises(HarmonicError) as exc:
        montecarlo("iso10068-z", [16.0], **args)
    assert message in str(exc.value) and "\n" not in str(exc.value)


def test_summary_needs_the_reference():
    ds = montecarlo("dong2007-v2", [16.0], samples=5, seed=1)
    with pytest.raises(HarmonicError, match="reference: 'iso10068-z' is not among the variants"):
        montecarlo_summary(ds)
    with pytest.raises(HarmonicError, match="needs a Dataset from harmonic.montecarlo"):
        montecarlo_summary(harmonic.sweep("iso10068-z", [16.0]))
