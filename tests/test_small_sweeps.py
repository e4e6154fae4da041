"""The fixed cost of a sweep cut without changing a bit: what is kept between calls cannot go stale.

``harmonic.sweep.model_arrays`` keeps each model's assembled arrays (read-only,
keyed by the model's value), ``harmonic.sweep.dataset`` keeps the pandas Index
of small coordinates, ``steady_response_many(stacked=...)`` solves a batch into
the sweep's own arrays, ``all_clean`` decides in one pass that no model needs
``check_finite`` and ``limits.check_memory`` answers small requests from a recent
reading. Each test below compares with the work done afresh.
"""

from __future__ import annotations

import dataclasses
import importlib

import numpy as np
import pytest
import xarray as xr

import harmonic
from harmonic import limits
from harmonic.assemble import assemble
from harmonic.catalog import PAPER, load
from harmonic.engine.products import KINDS
from harmonic.engine.steady import all_clean, steady_response_many
from harmonic.model import Element, Model, Point

sweep_module = importlib.import_module("harmonic.sweep")
model_arrays = sweep_module.model_arrays


def fresh(model):
    """The arrays of a model assembled now, without the cache."""
    return assemble(model.masses, model.stiffnesses, model.dampings, model.ends(), drive=model.drive_index,
                    tool_mass=model.tool_mass)


def same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def assert_same(a: xr.Dataset, b: xr.Dataset) -> None:
    xr.testing.assert_identical(a, b)
    for name in a.variables:
        assert same_bits(a[name].values, b[name].values), name


def test_cached_arrays_are_read_only_and_equal_to_a_fresh_assembly():
    model = load("dong2007-v2")
    arrays = model_arrays(model)
    assert model_arrays(model) is arrays                        # kept
    for got, want in zip(arrays, fresh(model)):
        assert not got.flags.writeable and same_bits(got, want)
    with pytest.raises(ValueError, match="read-only"):
        arrays[2][0, 0] = 1.0
    assert same_bits(arrays[2], fresh(model)[2])                # and so unchanged


def test_a_replaced_variant_is_another_key_and_an_equal_model_the_same():
    model = load("iso10068-z")
    k = model.parameters()["z1-z2.k"]
    stiffer = model.with_parameters(**{"z1-z2.k": 2 * k})
    K, K2 = model_arrays(model)[2], model_arrays(stiffer)[2]
    assert K2 is not K and same_bits(K2, fresh(stiffer)[2])
    assert K2[0, 1] == -2 * k and K[0, 1] == -k
    heavier = dataclasses.replace(model, tool_mass=7.0)
    assert model_arrays(heavier)[0][model.drive_index] == model_arrays(model)[0][model.drive_index] + 1.0
    twin = dataclasses.replace(model, path="elsewhere.toml")    # equal (path is not compared): same arrays
    assert twin == model and model_arrays(twin)[2] is K
    a = harmonic.sweep([model, dataclasses.replace(stiffer, id="stiffer")], [16.0, 30.0])
    assert not np.array_equal(a.total.values[0], a.total.values[1])


def test_models_equal_but_for_the_sign_of_a_zero_assemble_to_the_same_bits():
    """The cache is keyed by ``==``, which does not see the sign of a zero: the arrays do not either."""
    def model(zero):
        return Model(name="two", drive="b", points=(Point("a", "a", 1.0), Point("b", "b", 2.0)),
                     elements=(Element(("ground", "a"), k=100.0, c=1.0), Element(("a", "b"), k=50.0, c=zero),
                               Element(("ground", "b"), k=zero, c=zero)), tool_mass=zero)
    plus, minus = model(0.0), model(-0.0)
    assert plus == minus and hash(plus) == hash(minus)
    for x, y in zip(fresh(plus), fresh(minus)):
        assert same_bits(x, y)


def test_a_cached_sweep_equals_an_uncached_one_bit_for_bit(monkeypatch):
    freq = np.linspace(0.1, 1000.0, 1000)
    first = harmonic.sweep("all", freq)
    again = harmonic.sweep("all", freq)
    monkeypatch.setattr(sweep_module, "_ARRAYS", type(sweep_module._ARRAYS)())     # nothing kept
    monkeypatch.setattr(sweep_module, "_INDEXES", type(sweep_module._INDEXES)())
    monkeypatch.setattr(sweep_module, "ARRAYS_CACHE", 0)
    monkeypatch.setattr(sweep_module, "INDEX_CACHE", 0)
    uncached = harmonic.sweep("all", freq)
    assert not sweep_module._ARRAYS and not sweep_module._INDEXES
    assert_same(first, uncached)
    assert_same(again, uncached)


def test_datasets_share_nothing_writable():
    a, b = harmonic.sweep("all", [16.0, 30.0]), harmonic.sweep("all", [16.0, 30.0])
    for name in a.variables:
        assert a[name].values.flags.writeable or name in a.indexes, name
    a["point_name"].values[0, 0] = "changed"
    a["total"].values[...] = 0.0
    a["variant"].attrs["long_name"] = "changed"
    assert b["point_name"].values[0, 0] != "changed" and b["total"].values.min() > 0
    assert b["variant"].attrs["long_name"] == "Model variant"
    assert a.indexes["variant"] is not b.indexes["variant"] and a.indexes["variant"].name == "variant"


def test_the_cache_is_bounded(monkeypatch):
    monkeypatch.setattr(sweep_module, "_ARRAYS", type(sweep_module._ARRAYS)())
    monkeypatch.setattr(sweep_module, "_ARRAYS_BYTES", [0])
    monkeypatch.setattr(sweep_module, "ARRAYS_CACHE", 4)
    model = load("dong2007-v1")
    variants = [model.with_parameters(tool_mass=t + 0.5) for t in range(10)]
    for v in variants:
        model_arrays(v)
    assert len(sweep_module._ARRAYS) == 4
    assert sweep_module._ARRAYS_BYTES[0] == 4 * sum(a.nbytes for a in fresh(model))
    monkeypatch.setattr(sweep_module, "ARRAYS_CACHE_BYTES", 100)   # a model of 4 points no longer fits
    arrays = model_arrays(model)
    assert all(same_bits(x, y) for x, y in zip(arrays, fresh(model))) and not arrays[2].flags.writeable
    assert len(sweep_module._ARRAYS) == 4 and sweep_module._Key(model) not in sweep_module._ARRAYS


def test_a_batch_solved_into_the_stacked_arrays_equals_one_solved_into_its_own():
    models = [load(n) for n in PAPER]
    w = 2 * np.pi * np.linspace(1.0, 900.0, 800)
    N = max(m.n for m in models)

    def arrays():
        out = {k: np.full((len(models), w.size, N), np.nan) for k in (*KINDS, "share")}
        return out | {"displacement": np.full((len(models), w.size, N), np.nan, dtype=complex),
                      "total": np.full((len(models), w.size), np.nan)}

    def problems(out):
        result = []
        for i, model in enumerate(models):
            m, C, K = model_arrays(model)
            f = np.zeros(model.n)
            f[model.drive_index] = 200.0
            result.append((m, C, K, w, f, {k: v[i] if k == "total" else v[i, :, :model.n] for k, v in out.items()}))
        return result

    direct, copied = arrays(), arrays()
    for done in steady_response_many(problems(direct), stacked=direct):
        done()
    for done in steady_response_many(problems(copied)):
        done()
    for i, model in enumerate(models):
        for k in direct:
            got, want = (direct[k][i], copied[k][i]) if k == "total" else (direct[k][i, :, :model.n],
                                                                           copied[k][i, :, :model.n])
            assert same_bits(got, want), (model.id, k)


def test_all_clean_is_false_exactly_when_check_finite_has_work():
    f = np.array([16.0, 30.0])
    assert all_clean(np.array([[1.0, 2.0], [3.0, 1e-280]]), f)
    for bad in (np.inf, np.nan, 0.0, 1e-300):
        assert not all_clean(np.array([[1.0, 2.0], [3.0, bad]]), f), bad
    assert not all_clean(np.ones((1, 2)), np.array([16.0, 1e160]))      # w^2 overflows
    shares = harmonic.sweep("iso10068-z", np.linspace(1, 100, 600), tool_mass=1e300).share.values
    assert np.allclose(np.nansum(shares, axis=-1), 100.0)             # exact shares of underflowing powers


def test_a_recent_reading_of_the_available_memory_serves_small_requests_only(monkeypatch):
    calls = []

    def reader():
        calls.append(1)
        return 10**10

    monkeypatch.setattr(limits, "available_memory", reader)
    limits.check_memory(1e3, what="a small request")
    limits.check_memory(1e3, what="a small request")
    assert len(calls) == 1
    limits.check_memory(1e9, what="a large request")                   # above 1/64 of the reading: read again
    assert len(calls) == 2
    monkeypatch.setattr(limits, "available_memory", lambda: 10**4)     # another reader: never the old reading
    with pytest.raises(harmonic.HarmonicError, match="needs 20 kB of memory, 10 kB available"):
        limits.check_memory(2e4, what="x")
