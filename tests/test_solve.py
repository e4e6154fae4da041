"""The fast steady kernel (harmonic.engine.elimination) against batched np.linalg.solve.

Criteria: on the catalog models, 1e-12 relative, component by component, from
0.1 Hz to 10 kHz. On random models the two backward-stable solvers can only agree
to about eps * cond(D), so the forward deviation is held to
``max(1e-12, 16 eps cond(D))`` (normwise, per frequency) and the backward error
``|D Z - f| / (|D| |Z|)`` of the fast kernel to ``64 eps``, like LAPACK's.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import log_uniform, networks

from harmonic import HarmonicError, catalog
from harmonic.engine.elimination import SMALL_BATCH, default_threads, make_plan, solve_symmetric
from harmonic.engine.products import KINDS, product_rms, steady_powers
from harmonic.engine.steady import steady_response
from harmonic.engine.steady import displacement, dynamic_stiffness, reference_displacement
from harmonic.sweep import model_arrays

EPS = np.finfo(float).eps
WIDE = 2 * np.pi * np.geomspace(0.1, 1e4, 4001)     # 0.1 Hz .. 10 kHz [rad/s]
RANDOM = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def drive_force(model, f0=200.0):
    f = np.zeros(model.n)
    f[model.drive_index] = f0
    return f


def normwise(Z, R):
    """Per batch element: max_j |Z_j - R_j| / max_j |R_j|."""
    return np.abs(Z - R).max(axis=-1) / np.abs(R).max(axis=-1)


def backward_error(m, C, K, w, f, Z):
    D = dynamic_stiffness(m, C, K, w)
    r = np.einsum("...ij,...j->...i", D, Z) - f
    return np.abs(r).max(-1) / (np.abs(D).sum(-1).max(-1) * np.abs(Z).max(-1))


def check_against_lapack(m, C, K, w, f):
    Z = solve_symmetric(m, C, K, w, f)
    R = reference_displacement(m, C, K, w, f)
    cond = np.linalg.cond(dynamic_stiffness(m, C, K, w))
    dev = normwise(Z, R)
    assert np.all(dev <= np.maximum(1e-12, 16 * EPS * cond)), (dev.max(), cond[np.argmax(dev)])
    assert np.all(backward_error(m, C, K, w, f, Z) <= 64 * EPS)
    return Z, R


@pytest.mark.parametrize("name", catalog.names())
def test_catalog_models_agree_with_lapack_to_1e_12_componentwise(name):
    model = catalog.load(name)
    m, C, K = model_arrays(model)
    f = drive_force(model)
    Z = displacement(m, C, K, WIDE, f)
    R = reference_displacement(m, C, K, WIDE, f)
    assert Z.shape == R.shape == (WIDE.size, model.n)
    assert np.max(np.abs(Z - R) / np.abs(R)) <= 1e-12


@RANDOM
@given(networks(max_points=10))
def test_random_damped_models_agree_with_lapack(model):
    m, C, K = model_arrays(model)
    check_against_lapack(m, C, K, WIDE[::4], drive_force(model))


@RANDOM
@given(networks(max_points=8, zero_damping=True), st.booleans())
def test_zero_damping_away_from_resonance_agrees_with_lapack(model, undamped):
    """Dampers 0 (some, or all): D real and indefinite; the guard falls back where pivots are bad."""
    m, C, K = model_arrays(model)
    if undamped:
        C = np.zeros_like(C)
    wn = np.sqrt(np.abs(np.linalg.eigvals(np.linalg.solve(np.diag(m), K))))
    w = WIDE[::4]
    w = w[np.all(np.abs(w[:, None] / wn[None, :] - 1.0) > 0.02, axis=1)]   # >= 2 % from the undamped resonances
    check_against_lapack(m, C, K, w, drive_force(model))


@RANDOM
@given(networks(max_points=6), st.lists(log_uniform(1e-3, 1e3), min_size=6, max_size=6), st.data())
def test_general_force_vector_uses_forward_substitution(model, values, data):
    """Forces on several points: the plan orders them last and substitutes forward."""
    m, C, K = model_arrays(model)
    mask = data.draw(st.lists(st.booleans(), min_size=model.n, max_size=model.n).filter(any))
    f = np.where(mask, values[: model.n], 0.0)
    plan = make_plan((K != 0) | (C != 0), f != 0)
    assert set(plan.order[-sum(mask):]) == {i for i, x in enumerate(mask) if x}
    check_against_lapack(m, C, K, WIDE[::8], f)


def test_exactly_zero_pivot_is_flagged_and_solved_with_pivoting():
    """Undamped 2-point chain with D_11 = 0 exactly at w = 2: LAPACK pivots, the kernel falls back."""
    m, K, C = np.array([1.0, 1.0]), np.array([[4.0, -1.0], [-1.0, 1.0]]), np.zeros((2, 2))
    w = np.linspace(1.0, 3.0, 2001)
    assert w[1000] == 2.0
    f = np.array([0.0, 1.0])
    Z = solve_symmetric(m, C, K, w, f, chunk=256)
    R = reference_displacement(m, C, K, w, f)
    assert np.all(np.isfinite(Z))
    np.testing.assert_allclose(Z[1000], R[1000], rtol=1e-14)
    np.testing.assert_allclose(Z[1000], [-1.0, 0.0], atol=1e-15)   # exact: z1 = -1/(-1), z2 = D11/det = 0
    assert np.all(normwise(Z, R) <= 1e-10)


def test_growth_guard_flags_a_large_multiplier():
    """A tiny first pivot with a large coupling: |l| >> GROWTH, re-solved with pivoting."""
    m, C = np.array([1.0, 1.0]), np.full((2, 2), 0.0)
    K = np.array([[1.0 + 1e-9, -1e3], [-1e3, 2e6]])
    w = np.ones(SMALL_BATCH)
    f = np.array([0.0, 1.0])
    Z = solve_symmetric(m, C, K, w, f, growth=16.0)
    R = reference_displacement(m, C, K, w, f)
    Zu = solve_symmetric(m, C, K, w, f, growth=np.inf)      # unguarded: loses digits
    assert np.all(normwise(Z, R) <= 1e-12)
    assert normwise(Zu, R).max() > normwise(Z, R).max()


@pytest.mark.parametrize("size", [1, 6, 7, 8, 15, 21])
def test_chunk_boundaries_threads_and_strided_output(size):
    model = catalog.load("dong2007-v1")
    m, C, K = model_arrays(model)
    f = drive_force(model)
    w = 2 * np.pi * np.geomspace(1.0, 1e3, size)
    R = reference_displacement(m, C, K, w, f)
    big = np.full((size, 6), np.nan + 0j)
    Z = solve_symmetric(m, C, K, w, f, chunk=7, out=big[:, 1:5], threads=1)
    Z2 = solve_symmetric(m, C, K, w, f, chunk=7, threads=2)
    np.testing.assert_allclose(Z, R, rtol=1e-12)
    assert np.array_equal(Z, Z2)                               # threads change nothing
    assert np.isnan(big[:, [0, 5]]).all() and np.array_equal(big[:, 1:5], Z)


def test_broadcasting_parameter_batches_like_the_reference():
    """Parameters (P, 1, ...) against frequencies (F,): batch (P, F), sources non-contiguous."""
    model = catalog.load("dong2007-v2")
    rng = np.random.default_rng(5)
    P, F = 3, 700
    scale = rng.uniform(0.5, 2.0, size=(P, 1, 1))
    m, C, K = model_arrays(model)
    mb, Cb, Kb = m * scale, C[None, None] * scale[..., None], K[None, None] * scale[..., None] ** 2
    w = 2 * np.pi * np.geomspace(1.0, 1e3, F)
    f = drive_force(model)
    Z = displacement(mb, Cb, Kb, w, f)
    R = reference_displacement(mb, Cb, Kb, w, f)
    assert Z.shape == (P, F, model.n)
    np.testing.assert_allclose(Z, R, rtol=1e-12)
    Zt = displacement(m, C, K, w[:, None], np.stack([f, 2 * f]))   # omega (F, 1) x force (2, n)
    assert Zt.shape == (F, 2, model.n)
    np.testing.assert_allclose(Zt[:, 1], 2 * Zt[:, 0], rtol=1e-14)


def test_small_batches_and_non_symmetric_input_take_the_lapack_path():
    model = catalog.load("iso10068-z")
    m, C, K = model_arrays(model)
    f = drive_force(model)
    w = 2 * np.pi * np.array([16.0, 30.0, 60.0, 90.0])
    assert np.array_equal(displacement(m, C, K, w, f), reference_displacement(m, C, K, w, f))
    Kn = K.copy()
    Kn[0, 1] *= 1.5                                            # not symmetric: no symmetric elimination
    wide = WIDE[:SMALL_BATCH + 1]
    assert np.array_equal(displacement(m, C, Kn, wide, f), reference_displacement(m, C, Kn, wide, f))


def test_steady_powers_equal_the_product_formula():
    rng = np.random.default_rng(1)
    Z = rng.normal(size=(50, 4)) + 1j * rng.normal(size=(50, 4))
    w = rng.uniform(1.0, 1e4, size=50)
    m, Cd, Kd = rng.uniform(0.1, 10, 4), rng.uniform(1, 100, 4), rng.uniform(1e3, 1e5, 4)
    V, A = 1j * w[:, None] * Z, -(w[:, None] ** 2) * Z
    expect = {"inertia": m * product_rms(A, V), "loss": Cd * product_rms(V, V), "elasticity": Kd * product_rms(Z, V)}
    p = steady_powers(Z, w, m, Cd, Kd)
    for k in KINDS:
        np.testing.assert_allclose(p[k], expect[k], rtol=1e-14)
    q = steady_powers(Z[0], w, m, Cd, Kd)                      # Z (n,) broadcast against omega (F,)
    assert q["loss"].shape == (50, 4)


@pytest.mark.parametrize("nfreq", [4, 3000])
def test_steady_response_fills_views_and_matches_the_two_step_path(nfreq, monkeypatch):
    """Fused chunked path (3000) and the small-batch path (4) fill the same views with the same numbers.

    The numpy kernel on both paths (the cost model would take the compiled one once numba is
    loaded; it agrees to ~1e-13, tests/test_compiled.py).
    """
    monkeypatch.setenv("HARMONIC_ENGINE", "numpy")
    model = catalog.load("dong2007-v3")
    m, C, K = model_arrays(model)
    f = drive_force(model)
    w = 2 * np.pi * np.geomspace(1.0, 1e3, nfreq)
    n = model.n
    arrays = {k: np.full((2, w.size, n + 1), -1.0) for k in (*KINDS, "share")}
    total = np.full((2, w.size), -1.0)
    disp = np.zeros((2, w.size, n + 1), dtype=complex)
    out = {k: v[1, :, :n] for k, v in arrays.items()} | {"total": total[1], "displacement": disp[1, :, :n]}
    Z, p = steady_response(m, C, K, w, f, out=out)
    Zr = displacement(m, C, K, w, f)
    q = steady_powers(Zr, w, m, np.diagonal(C), np.diagonal(K))
    np.testing.assert_allclose(disp[1, :, :n], Zr, rtol=1e-14)
    per_point = q["inertia"] + q["loss"] + q["elasticity"]
    for k in KINDS:
        np.testing.assert_allclose(arrays[k][1, :, :n], q[k], rtol=1e-14)
    np.testing.assert_allclose(total[1], per_point.sum(-1), rtol=1e-14)
    np.testing.assert_allclose(arrays["share"][1, :, :n], 100 * per_point / per_point.sum(-1)[:, None], rtol=1e-14)
    assert all((v[0] == -1).all() and (v[1, :, n] == -1).all() for v in arrays.values()) and (total[0] == -1).all()
    assert np.shares_memory(p["total"], total) and np.shares_memory(Z, disp)


def test_plan_orders_the_drive_last_without_fill_on_trees():
    model = catalog.load("dong2007-v4")
    m, C, K = model_arrays(model)
    plan = make_plan(K != 0, drive_force(model) != 0)
    assert plan.order[-1] == model.drive_index
    assert plan.stored == {(i, j) for i in range(4) for j in range(4) if K[i, j] != 0 and
                           plan.order.index(i) <= plan.order.index(j)}
    dense = make_plan(np.ones((4, 4), dtype=bool), [True, False, False, False])
    assert dense.order[-1] == 0 and len(dense.stored) == 10


def test_thread_count_from_the_environment(monkeypatch):
    monkeypatch.setenv("HARMONIC_NUM_THREADS", "3")
    assert default_threads() == 3
    monkeypatch.setenv("HARMONIC_NUM_THREADS", "0")
    assert default_threads() == len(os.sched_getaffinity(0))
    monkeypatch.setenv("HARMONIC_NUM_THREADS", "many")
    with pytest.raises(HarmonicError, match="HARMONIC_NUM_THREADS"):
        default_threads()
    monkeypatch.delenv("HARMONIC_NUM_THREADS")
    assert default_threads() == 1


def test_steady_response_with_threads_is_identical(monkeypatch):
    """The chunk hook keeps per-thread scratch: two threads give the same bits as one."""
    model = catalog.load("dong2007-v1")
    m, C, K = model_arrays(model)
    w = 2 * np.pi * np.linspace(0.1, 1000.0, 20 * 4096 + 5)
    f = drive_force(model)
    monkeypatch.setenv("HARMONIC_NUM_THREADS", "1")
    Z1, p1 = steady_response(m, C, K, w, f, out={"total": None})
    monkeypatch.setenv("HARMONIC_NUM_THREADS", "2")
    Z2, p2 = steady_response(m, C, K, w, f, out={"total": None})
    assert np.array_equal(Z1, Z2) and all(np.array_equal(p1[k], p2[k]) for k in p1)
