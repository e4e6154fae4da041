"""The compiled steady kernel (harmonic.engine.compiled) against np.linalg.solve and the numpy kernel.

Same criteria as tests/test_solve.py: 1e-12 relative, component by component, on
the catalog models from 0.1 Hz to 10 kHz; on random models the forward deviation
from LAPACK within ``max(1e-12, 16 eps cond(D))`` and the backward error within
``64 eps``. The powers, totals and shares must equal the closed forms of
:func:`harmonic.engine.products.steady_powers` applied to the reference displacement.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import networks
from test_solve import EPS, WIDE, backward_error, drive_force, normwise

import harmonic
from harmonic import HarmonicError, catalog
from harmonic.engine import compiled
from harmonic.engine.elimination import SMALL_BATCH
from harmonic.engine.products import KINDS, steady_powers, total_and_share
from harmonic.engine.steady import steady_response
from harmonic.engine.steady import dynamic_stiffness, reference_displacement
from harmonic.sweep import model_arrays

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba is not importable")
RANDOM = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture
def engine(monkeypatch):
    """Select the engine by HARMONIC_ENGINE for the test's duration."""
    def use(name):
        monkeypatch.setenv("HARMONIC_ENGINE", name)
    return use


def compiled_response(m, C, K, w, f):
    """steady_response forced through the compiled kernel: (Z, powers with total and share)."""
    assert w.size >= SMALL_BATCH and compiled.use_compiled(w.size)       # HARMONIC_ENGINE=numba (callers)
    return steady_response(m, C, K, w, f, out={"total": None, "share": None})


def reference_powers(m, C, K, w, f):
    R = reference_displacement(m, C, K, w, f)
    return R, total_and_share(steady_powers(R, w, m, np.diagonal(C), np.diagonal(K)))


@pytest.mark.parametrize("name", catalog.names())
def test_catalog_models_agree_with_lapack_to_1e_12_componentwise(name, engine):
    engine("numba")
    model = catalog.load(name)
    m, C, K = model_arrays(model)
    f = drive_force(model)
    Z, p = compiled_response(m, C, K, WIDE, f)
    R, q = reference_powers(m, C, K, WIDE, f)
    assert np.max(np.abs(Z - R) / np.abs(R)) <= 1e-12
    for k in (*KINDS, "total", "share"):
        assert np.max(np.abs(p[k] - q[k]) / np.abs(q[k])) <= 1e-12, k


@RANDOM
@given(networks(max_points=10), st.sampled_from([1, 7, 512]))
def test_random_damped_models_agree_with_lapack(model, block):
    """Any block length (a block boundary inside the batch, a last partial block)."""
    m, C, K = model_arrays(model)
    f = drive_force(model)
    w = WIDE[::3]
    out = {k: np.empty((w.size, model.n)) for k in (*KINDS, "share")} | {
        "total": np.empty(w.size), "displacement": np.empty((w.size, model.n), dtype=complex)}
    from harmonic.engine.elimination import make_plan

    plan = make_plan((K != 0) | (C != 0), f != 0)
    flag = compiled.steady_response_compiled(plan, m, C, K, w, 200.0, model.drive_index, out, growth=16.0,
                                             block=block)
    keep = ~flag                                     # flagged ones are re-solved by steady_response
    Z, R = out["displacement"][keep], reference_displacement(m, C, K, w[keep], f)
    cond = np.linalg.cond(dynamic_stiffness(m, C, K, w[keep]))
    assert np.all(normwise(Z, R) <= np.maximum(1e-12, 16 * EPS * cond))
    assert np.all(backward_error(m, C, K, w[keep], f, Z) <= 64 * EPS)
    q = total_and_share(steady_powers(Z, w[keep], m, np.diagonal(C), np.diagonal(K)))
    for k in (*KINDS, "total", "share"):
        np.testing.assert_allclose(out[k][keep], q[k], rtol=1e-13, atol=0)


@RANDOM
@given(networks(max_points=8, zero_damping=True), st.booleans())
def test_zero_damping_away_from_resonance_agrees_with_lapack(model, undamped):
    """Dampers 0 (some or all): D real and indefinite; flagged frequencies are re-solved with pivoting."""
    import os

    os.environ["HARMONIC_ENGINE"] = "numba"
    try:
        m, C, K = model_arrays(model)
        if undamped:
            C = np.zeros_like(C)
        wn = np.sqrt(np.abs(np.linalg.eigvals(np.linalg.solve(np.diag(m), K))))
        w = WIDE[::2]
        w = w[np.all(np.abs(w[:, None] / wn[None, :] - 1.0) > 0.02, axis=1)]
        if w.size < SMALL_BATCH:
            return
        f = drive_force(model)
        Z, p = compiled_response(m, C, K, w, f)
        R, q = reference_powers(m, C, K, w, f)
        cond = np.linalg.cond(dynamic_stiffness(m, C, K, w))
        assert np.all(normwise(Z, R) <= np.maximum(1e-12, 16 * EPS * cond))
        assert np.all(backward_error(m, C, K, w, f, Z) <= 64 * EPS)
    finally:
        del os.environ["HARMONIC_ENGINE"]


def test_exactly_zero_pivot_is_flagged_and_solved_with_pivoting(engine):
    """Undamped chain with D_11 = 0 exactly at w = 2: the kernel flags it, LAPACK solves it."""
    engine("numba")
    m, K, C = np.array([1.0, 1.0]), np.array([[4.0, -1.0], [-1.0, 1.0]]), np.zeros((2, 2))
    w = np.linspace(1.0, 3.0, 2001)
    assert w[1000] == 2.0
    f = np.array([0.0, 1.0])
    Z, p = compiled_response(m, C, K, w, f)
    R, q = reference_powers(m, C, K, w, f)
    assert np.all(np.isfinite(Z)) and np.all(np.isfinite(p["share"]))
    np.testing.assert_allclose(Z[1000], [-1.0, 0.0], atol=1e-15)
    assert np.all(normwise(Z, R) <= 1e-10)
    np.testing.assert_allclose(p["total"], q["total"], rtol=1e-10)


def test_growth_guard_flags_a_large_multiplier(engine):
    """A tiny first pivot with a large coupling: flagged, re-solved; unguarded it loses digits."""
    engine("numba")
    m, C = np.array([1.0, 1.0]), np.zeros((2, 2))
    K = np.array([[1.0 + 1e-9, -1e3], [-1e3, 2e6]])
    w = np.ones(SMALL_BATCH)
    f = np.array([0.0, 1.0])
    Z, _ = compiled_response(m, C, K, w, f)
    R = reference_displacement(m, C, K, w, f)
    assert np.all(normwise(Z, R) <= 1e-12)
    from harmonic.engine.elimination import make_plan

    out = {k: np.empty((w.size, 2)) for k in (*KINDS, "share")} | {
        "total": np.empty(w.size), "displacement": np.empty((w.size, 2), dtype=complex)}
    plan = make_plan((K != 0) | (C != 0), f != 0)
    assert compiled.steady_response_compiled(plan, m, C, K, w, 1.0, 1, out, growth=16.0).all()
    assert not compiled.steady_response_compiled(plan, m, C, K, w, 1.0, 1, out, growth=np.inf).any()
    assert normwise(out["displacement"], R).max() > normwise(Z, R).max()


def test_non_finite_pivot_is_flagged():
    """An overflowing frequency: pivots are infinite or NaN, every frequency is flagged."""
    from harmonic.engine.elimination import make_plan

    model = catalog.load("dong2007-v2")
    m, C, K = model_arrays(model)
    w = np.full(600, 1e160)
    out = {k: np.empty((w.size, 4)) for k in (*KINDS, "share")} | {
        "total": np.empty(w.size), "displacement": np.empty((w.size, 4), dtype=complex)}
    plan = make_plan((K != 0) | (C != 0), drive_force(model) != 0)
    assert compiled.steady_response_compiled(plan, m, C, K, w, 200.0, model.drive_index, out, growth=16.0).all()


def test_sweep_is_the_same_with_either_engine(engine):
    """The paper's study on 60,001 frequencies: compiled (auto) and numpy kernels agree to 1e-12."""
    f = np.linspace(0.1, 1000.0, 60_001)
    engine("numba")
    fast = harmonic.sweep("all", f)
    engine("numpy")
    slow = harmonic.sweep("all", f)
    for k in (*KINDS, "share", "total", "displacement"):
        a, b = fast[k].values, slow[k].values
        assert np.array_equal(np.isnan(a), np.isnan(b)), k
        ok = ~np.isnan(b)
        assert np.max(np.abs(a[ok] - b[ok]) / np.abs(b[ok])) <= 1e-12, k
    assert fast.attrs == slow.attrs and list(fast.data_vars) == list(slow.data_vars)


def test_sweep_with_the_compiled_kernel_reports_an_undamped_resonance(engine):
    """At a resonance of an undamped model the pivoting fallback raises: a one-line error, as before."""
    engine("numba")
    model = harmonic.Model(name="undamped", id="undamped", drive="p1", points=(harmonic.Point("p1", "p1", 1.0),),
                           elements=(harmonic.Element(("ground", "p1"), k=(2 * np.pi) ** 2, c=0.0),), tool_mass=0.0)
    f = np.linspace(0.5, 1.5, 1001)
    assert 1.0 in f
    with pytest.raises(HarmonicError, match="resonance"):
        harmonic.sweep([model], f, tool_mass=0.0)


def test_engine_selection(engine):
    engine("auto")
    assert not compiled.use_compiled(10)                  # the cost model (harmonic.engine.cost)
    compiled._kernel()                                    # numba imported, the kernel loaded: it pays
    assert compiled.use_compiled(10**6)
    engine("numba")
    assert compiled.use_compiled(1)
    engine("numpy")
    assert not compiled.use_compiled(10**9) and not compiled.available()
    engine("fortran")
    with pytest.raises(HarmonicError, match="HARMONIC_ENGINE"):
        compiled.use_compiled(10)


@pytest.mark.parametrize("nthreads", [2, 3])
def test_threads_give_identical_bits(nthreads):
    """Contiguous frequency ranges on several threads: the same bits as one thread (F not a block multiple)."""
    from harmonic.engine.elimination import make_plan

    model = catalog.load("dong2007-v4")
    m, C, K = model_arrays(model)
    f = drive_force(model)
    w = 2 * np.pi * np.geomspace(0.1, 1e4, 7 * compiled.BLOCK + 129)
    plan = make_plan((K != 0) | (C != 0), f != 0)

    def run(nt):
        out = {k: np.full((w.size, 4), np.nan) for k in (*KINDS, "share")} | {
            "total": np.full(w.size, np.nan), "displacement": np.full((w.size, 4), np.nan, dtype=complex)}
        flag = compiled.steady_response_compiled(plan, m, C, K, w, 200.0, model.drive_index, out, growth=16.0,
                                                 nthreads=nt)
        return flag, out

    flag1, one = run(1)
    flagn, many = run(nthreads)
    assert not flag1.any() and np.array_equal(flag1, flagn)
    assert all(np.array_equal(one[k], many[k]) for k in one)
    assert all(np.isfinite(v).all() for v in many.values())     # every range was filled


def test_thread_count_of_the_compiled_kernel(monkeypatch):
    monkeypatch.delenv("HARMONIC_NUM_THREADS", raising=False)
    import os

    cores = len(os.sched_getaffinity(0))
    assert compiled.threads() == min(cores, compiled.MAX_THREADS)    # default: the usable cores, capped
    monkeypatch.setenv("HARMONIC_NUM_THREADS", "0")
    assert compiled.threads() == cores
    monkeypatch.setenv("HARMONIC_NUM_THREADS", "1")
    assert compiled.threads() == 1
    monkeypatch.setenv("HARMONIC_NUM_THREADS", "-2")
    with pytest.raises(HarmonicError, match="HARMONIC_NUM_THREADS"):
        compiled.threads()
