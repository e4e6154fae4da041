"""Batched steady kernels (harmonic.engine.steady.steady_batch) and the engine's cost model.

Every kernel (LAPACK, the grouped numpy elimination, the batched compiled loop)
must give the displacements, powers, totals and shares of ``reference_displacement``
+ ``steady_powers`` to 1e-12 relative (the well-conditioned catalog and random
damped models here); the cost model must keep numba out of small sweeps and
never pick the elementwise elimination where LAPACK is cheaper.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import networks

import harmonic
from harmonic.engine import compiled, cost
from harmonic.engine.elimination import make_plan, solve_symmetric
from harmonic.engine.products import KINDS, steady_powers, total_and_share
from harmonic.engine.steady import reference_displacement, steady_batch, steady_response
from harmonic.sweep import dataset, model_arrays

ENGINES = ["lapack", "numpy"] + (["compiled"] if compiled.available() else [])


def batch_of(model, G, *, seed=0):
    """G random variations (x0.5..2 per parameter) of one model: m (G, n), C, K (G, n, n), force (G, n)."""
    rng = np.random.default_rng(seed)
    params = model.parameters()
    ms, Cs, Ks = [], [], []
    for _ in range(G):
        p = {k: v * rng.uniform(0.5, 2.0) for k, v in params.items() if k != "tool_mass" and v > 0}
        m, C, K = model_arrays(model.with_parameters(**p))
        ms.append(m), Cs.append(C), Ks.append(K)
    f = np.zeros((G, model.n))
    f[:, model.drive_index] = rng.uniform(50, 300, G)
    return np.array(ms), np.array(Cs), np.array(Ks), f


def reference(m, C, K, w, f):
    Z = reference_displacement(m[:, None], C[:, None], K[:, None], w, f[:, None])
    p = steady_powers(Z, w, m[:, None], np.diagonal(C, axis1=-2, axis2=-1)[:, None],
                      np.diagonal(K, axis1=-2, axis2=-1)[:, None])
    return Z, total_and_share(p)


def assert_close(Z, p, R, q, tol=1e-12):
    assert np.max(np.abs(Z - R) / np.abs(R)) <= tol
    for k in (*KINDS, "total", "share"):
        assert np.max(np.abs(p[k] - q[k]) / np.abs(q[k])) <= tol, k


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("F", [3, 700, 9000])       # many models per chunk, a few, chunks within a model
def test_batch_kernels_agree_with_lapack(engine, F):
    model = harmonic.load("dong2007-v2")
    m, C, K, f = batch_of(model, 5)
    w = 2 * np.pi * np.geomspace(0.1, 1e4, F)
    Z, p = steady_batch(m, C, K, w, f, engine=engine)
    assert_close(Z, p, *reference(m, C, K, w, f))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model=networks(max_points=6), G=st.integers(1, 4), F=st.integers(1, 40))
def test_random_batches_agree_with_lapack(model, G, F):
    m, C, K, f = batch_of(model, G, seed=G * F)
    w = 2 * np.pi * np.geomspace(0.5, 2000.0, F)
    R, q = reference(m, C, K, w, f)
    for engine in ENGINES:
        Z, p = steady_batch(m, C, K, w, f, engine=engine)
        cond = np.linalg.cond(K[:, None] - w[:, None, None] ** 2 * (m[:, None, :, None] * np.eye(model.n))
                              + 1j * w[:, None, None] * C[:, None])
        tol = np.maximum(1e-12, 64 * np.finfo(float).eps * cond)
        dev = np.abs(Z - R).max(-1) / np.abs(R).max(-1)
        assert np.all(dev <= tol), (engine, dev.max())


def test_grouped_elimination_is_bit_identical_to_one_model_at_a_time():
    model = harmonic.load("dong2007-v4")
    m, C, K, f = batch_of(model, 4)
    w = 2 * np.pi * np.geomspace(1, 1000, 1000)
    grouped = solve_symmetric(m[:, None], C[:, None], K[:, None], w, f[:, None])
    for chunk in (None, 300, 2500):
        again = solve_symmetric(m[:, None], C[:, None], K[:, None], w, f[:, None], chunk=chunk)
        assert np.array_equal(again, grouped)
    alone = np.stack([solve_symmetric(m[g], C[g], K[g], w, f[g]) for g in range(4)])
    assert np.array_equal(grouped, alone)


def test_sweep_groups_variants_to_rounding(monkeypatch):
    """The paper's five systems at 1000 frequencies (one padded batch) vs one at a time: within 1e-15.

    The numpy kernel on both sides (once numba is loaded a lone model may take the compiled one).
    """
    monkeypatch.setenv("HARMONIC_ENGINE", "numpy")
    f = np.geomspace(1, 1000, 1000)
    ds = harmonic.sweep("all", f)
    for i, variant in enumerate(harmonic.PAPER):
        model = harmonic.load(variant)
        m, C, K = model_arrays(model)
        force = np.zeros(model.n)
        force[model.drive_index] = 200.0
        Z, p = steady_response(m, C, K, 2 * np.pi * f, force, out={"total": None, "share": None})
        n = model.n
        assert np.max(np.abs(ds.displacement.values[i, :, :n] - Z) / np.abs(Z)) <= 1e-15
        for k in (*KINDS, "share"):
            assert np.max(np.abs(ds[k].values[i, :, :n] - p[k]) / np.abs(p[k])) <= 1e-15, k
        assert np.max(np.abs(ds.total.values[i] - p["total"]) / p["total"]) <= 1e-15
        assert np.isnan(ds.share.values[i, :, n:]).all()


def test_undamped_resonance_in_a_group_names_the_model():
    model = harmonic.Model(name="undamped", id="undamped", drive="p1", points=(harmonic.Point("p1", "p1", 1.0),),
                           elements=(harmonic.Element(("ground", "p1"), k=(2 * np.pi) ** 2, c=0.0),), tool_mass=0.0)
    damped = model.with_parameters(**{"ground-p1.c": 0.5})
    damped = harmonic.Model(name="damped", id="damped", drive="p1", points=damped.points,
                            elements=damped.elements, tool_mass=0.0)
    f = np.linspace(0.5, 1.5, 1001)
    with pytest.raises(harmonic.HarmonicError, match="'undamped'.*resonance"):
        harmonic.sweep([damped, model], f, tool_mass=0.0)


def test_dataset_builder_equals_the_public_constructor():
    dv = {"a": (("v", "f"), np.ones((2, 3)), {"units": "W"})}
    cv = {"v": ("v", ["x", "yy"], {"long_name": "V"}), "f": ("f", np.arange(3.0), {}),
          "pn": (("v",), np.array(["a", "b"]), {})}
    a, b = dataset(dv, cv, {"t": 1}), xr.Dataset(dv, coords=cv, attrs={"t": 1})
    xr.testing.assert_identical(a, b)
    assert a.v.dtype == b.v.dtype and list(a.indexes) == list(b.indexes)


def _plan(kind, n):
    pat = np.eye(n, dtype=bool) | np.eye(n, k=1, dtype=bool) | np.eye(n, k=-1, dtype=bool) if kind == "chain" \
        else np.ones((n, n), dtype=bool)
    return make_plan(pat, [False] * (n - 1) + [True])


def test_cost_model_choices(monkeypatch):
    """Fresh-process view (numba not loaded): LAPACK for dense 80-point models, the elimination for chains."""
    monkeypatch.setattr(cost, "_load_cost", lambda c: c["LOAD_IMPORT"])
    monkeypatch.setattr(cost, "_REGRET", [0.0])
    assert cost.choose(_plan("dense", 80), 1000) == "lapack"
    assert cost.choose(_plan("chain", 80), 1000) == "numpy"
    assert cost.choose(_plan("chain", 4), 1000) == "numpy"
    assert cost.choose(_plan("chain", 4), 10**7) == "compiled"       # worth the import
    monkeypatch.setattr(cost, "_load_cost", lambda c: 0.0)            # loaded: the compiled kernel
    assert cost.choose(_plan("chain", 4), 1000) == "compiled"
    assert cost.choose(_plan("dense", 80), 10**4) == "compiled"
    for n in (120, 160, 200):                                          # LAPACK takes over (issue 22)
        assert cost.choose(_plan("dense", n), 10**3) == cost.choose(_plan("dense", n), 10**4) == "lapack"


def test_ski_rental_loads_numba_once_the_regret_pays_for_it(monkeypatch):
    monkeypatch.setattr(cost, "_load_cost", lambda c: c["LOAD_IMPORT"])
    monkeypatch.setattr(cost, "_REGRET", [0.0])
    plan, choices = _plan("chain", 4), []
    for _ in range(2000):
        choices.append(cost.choose(plan, 100_000))
        if choices[-1] == "compiled":
            break
    t = cost.estimate(plan, 100_000)
    load = cost.constants()["LOAD_IMPORT"]
    calls = len(choices)
    assert choices[-1] == "compiled" and set(choices[:-1]) == {"numpy"}
    assert calls == int(np.ceil(cost.PRELOAD * load / (t["numpy"] - (t["compiled"] - load))))


def test_cost_override_and_errors(monkeypatch):
    monkeypatch.setenv("HARMONIC_COST", '{"LOAD_IMPORT": 1e9}')
    assert cost.constants()["LOAD_IMPORT"] == 1e9
    monkeypatch.setenv("HARMONIC_COST", '{"BOGUS": 1}')
    with pytest.raises(harmonic.HarmonicError, match="unknown constant 'BOGUS'"):
        cost.constants()
    monkeypatch.setenv("HARMONIC_COST", "[1")
    with pytest.raises(harmonic.HarmonicError, match="HARMONIC_COST must be a JSON object"):
        cost.constants()


def test_small_sweep_command_does_not_import_numba(tmp_path):
    code = ("import sys; from harmonic.cli import main; rc = main(['sweep', '--variants', 'all', '--out', "
            f"{str(tmp_path / 's.nc')!r}]); print(rc, 'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split()[-2:] == ["0", "False"]
