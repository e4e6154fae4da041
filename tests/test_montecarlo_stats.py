"""Chunked Monte Carlo statistics (harmonic.montecarlo.montecarlo_stats) equal the in-memory summary."""

from __future__ import annotations

import numpy as np
import pytest

from harmonic import HarmonicError
from harmonic.montecarlo import montecarlo, montecarlo_stats, montecarlo_summary

F = [16.0, 30.0, 60.0, 90.0, 120.0]


def same(a, b):
    return np.array_equal(a.values, b.transpose(*a.dims).values, equal_nan=True)


@pytest.mark.parametrize("budget", [1 << 28, 20_000])      # one block; a block per frequency, small sample chunks
def test_chunked_statistics_equal_the_in_memory_summary(budget):
    kw = dict(samples=300, spread={"*.k": 0.2, "*.mass": 0.1}, seed=7)
    full = montecarlo("all", F, **kw)
    ref = montecarlo_summary(full, quantiles=(0.1, 0.5, 0.9))
    s = montecarlo_stats("all", F, quantiles=(0.1, 0.5, 0.9), budget=budget, **kw)
    for k in ("total", "segment_share", "relative_error_quantile", "closest", "closest_all", "closest_mean"):
        assert same(s[k], ref[k]), k
    np.testing.assert_allclose(s.total_mean.values, full.total.mean("sample").values, rtol=1e-12)
    np.testing.assert_allclose(s.total_std.values, full.total.std("sample").values, rtol=1e-12)
    assert s.total.attrs["units"] == "W" and s.segment_share.attrs["units"] == "%"


def test_on_dask_equals_in_process():
    pytest.importorskip("dask")
    kw = dict(samples=200, seed=3, budget=30_000)
    a = montecarlo_stats(["iso10068-z", "dong2007-v2", "dong2007-v4"], F, **kw)
    b = montecarlo_stats(["iso10068-z", "dong2007-v2", "dong2007-v4"], F, parallel=True, **kw)
    assert all(same(a[k], b[k]) for k in a.data_vars)


def test_without_reference_and_errors():
    s = montecarlo_stats("dong2007-v2", [16.0], samples=50, seed=1)
    assert set(s.data_vars) == {"total_mean", "total_std", "total", "segment_share"}
    with pytest.raises(HarmonicError, match=r"quantiles must be in \[0, 1\]"):
        montecarlo_stats("dong2007-v2", [16.0], samples=5, seed=1, quantiles=[2.0])
    with pytest.raises(HarmonicError, match=r"the Monte Carlo study \(1 variants x 10000000000000 samples x 1 "
                                            r"frequencies\) needs .* of memory"):
        montecarlo_stats("dong2007-v2", [16.0], samples=10**13, seed=1)
    with pytest.raises(HarmonicError, match="needs .* of memory"):
        montecarlo("dong2007-v2", np.geomspace(1, 1000, 1000), samples=10**8, seed=1)
