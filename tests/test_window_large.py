"""The window measure of large models: the low-rank factor of the P2^2 kernel.

Beyond the compact contraction (about 12 points) the transient x transient square is
``xi M xi^T`` with the pair kernel M (P x P, P = n (2n + 1)); M is the Gram matrix of real
exponentials on [0, T], and a pivoted Cholesky factor ``M ~ L L^T`` of rank r << P replaces
it (``harmonic.engine.window._low_rank``). These tests hold the factor to the dense kernel
(``LOW_RANK = 0``) and to the quadrature of the time signal, check its truncation bound,
and that lightly damped models (a factor of nearly full rank) keep the dense kernel.
"""

import numpy as np
import pytest

import harmonic.engine.window as window
from harmonic.engine.products import KINDS
from validation.bench.window import chain

W = 2 * np.pi * np.array([2.0, 17.0, 90.0, 400.0])


def _agree(a, b, *, tol):
    """|a - b| <= tol max(|b|, FLOOR x the largest of the kind): the accuracy guard's own terms."""
    for key in KINDS:
        scale = np.abs(b[key]).max(axis=-1, keepdims=True)
        np.testing.assert_array_less(np.abs(a[key] - b[key]), tol * np.maximum(np.abs(b[key]), window.FLOOR * scale)
                                     + 1e-300, err_msg=key)


def _dense(monkeypatch):
    monkeypatch.setattr(window, "LOW_RANK", 0.0)


@pytest.mark.parametrize("T", [0.5, 300.0])
def test_factor_gives_the_dense_kernels_numbers(monkeypatch, T):
    m, C, K, f = chain(16)
    pr = window.prepare_window(m, C, K, T).parts[0][1]
    assert not pr.compact and pr.M is None and pr.L.shape[2] < pr.I.size // 4
    fast = window.window_powers(m, C, K, W, f, T, return_mean=True)
    _dense(monkeypatch)
    assert window.prepare_window(m, C, K, T).parts[0][1].L is None
    ref = window.window_powers(m, C, K, W, f, T, return_mean=True)
    assert not fast["recomputed"].any() and not ref["recomputed"].any()
    # each side is within TOLERANCE (on the mean square: half of it on the RMS) of the exact value
    _agree(fast, ref, tol=window.TOLERANCE)
    for key in KINDS:                                   # the means do not involve P2^2: the same numbers
        np.testing.assert_array_equal(fast[f"{key}_mean"], ref[f"{key}_mean"])


def test_residual_of_the_factor_is_within_its_bound():
    """E = M - L L^T: E_ii <= LOW_RANK M_ii, and |xi E xi^T| <= (sum_i |xi_i| sqrt(E_ii))^2 for any xi."""
    m, C, K, _ = chain(14)
    pr = window.prepare_window(m, C, K, 300.0).parts[0][1]
    I, J = np.triu_indices(2 * 14)
    pidx = np.zeros((28, 28), dtype=np.intp)
    pidx[I, J] = pidx[J, I] = np.arange(I.size)
    kern = window._pair_coordinates(pr.lam, pr.sig, np.array([[300.0]]), I, J, pidx)[0]
    M = window._dense_kernel(kern, 10**8)[0]
    L, resid = window._low_rank(kern, cap=I.size // 4)
    E = M - L[0] @ L[0].T
    diag = np.diag(M)
    assert L.shape[2] < I.size // 4 and np.all(resid[0] <= window.LOW_RANK * diag)        # the stopping rule
    # rounding: Cholesky's backward error, (r + 1) eps per entry of |L| |L|^T (whose diagonal is M's), and the
    # kernel entries' own (two phi each, cancelling in 2 Re: relative to the larger terms, not to a small M_ii).
    # On a small diagonal entry it is measured at 37 r eps M_ii here and 79 r eps M_ii under an emulated older
    # CPU, but at most 13 eps max(M_ii) on either: the scale is sqrt(M_ii max M_jj) (|M_ij| <= sqrt(M_ii M_jj)).
    rounding = 64 * L.shape[2] * np.finfo(float).eps
    assert np.all(np.abs(np.diag(E)) <= window.LOW_RANK * diag + rounding * np.sqrt(diag * diag.max()))
    xi = np.random.default_rng(1).standard_normal((50, I.size)) * np.geomspace(1e-3, 1e3, I.size)
    err = np.abs(np.einsum("ap,pq,aq->a", xi, E, xi))
    assert np.all(err <= (np.abs(xi) @ np.sqrt(resid[0])) ** 2 + rounding * (np.abs(xi) @ np.sqrt(diag)) ** 2)


def test_lightly_damped_chain_keeps_the_dense_kernel():
    """Slow decays (sigma_P + sigma_Q near 0): the factor would need more than P/4 rows; the dense kernel, exact."""
    m, C, K, f = chain(14)
    C = 0.01 * C
    pr = window.prepare_window(m, C, K, 300.0).parts[0][1]
    assert pr.L is None and pr.M is not None


def test_forty_point_chain_agrees_with_the_quadrature_of_the_time_signal():
    m, C, K, f = chain(40)
    T = 1.0
    got = window.window_powers(m, C, K, W[[0, 3]], f, T, return_mean=True)
    assert window.prepare_window(m, C, K, T).parts[0][1].L is not None
    for i, w in enumerate(W[[0, 3]]):
        ref = window.quadrature_window(m, C, K, w, f, T, return_mean=True)
        for key in KINDS:
            scale = np.abs(ref[key]).max()
            allowed = 1e-10 * np.maximum(np.abs(ref[key]), 1e-6 * scale)
            np.testing.assert_array_less(np.abs(got[key][i] - ref[key]), allowed, err_msg=key)
            # the means (signed, a mean of inertia power is the kinetic energy's change over T) against the RMS
            np.testing.assert_array_less(np.abs(got[f"{key}_mean"][i] - ref[f"{key}_mean"]), 1e-10 * scale, err_msg=key)


def test_batch_of_models_converging_at_different_ranks_gives_each_models_numbers():
    m, C, K, f = chain(14)
    Cb = np.stack([C, 0.5 * C])
    batch = window.window_powers(m, Cb, K, W[:, None], f, 300.0)
    for b in range(2):
        one = window.window_powers(m, Cb[b], K, W, f, 300.0)
        _agree({k: batch[k][:, b] for k in KINDS}, one, tol=window.TOLERANCE)


def test_memory_estimate_covers_the_prepared_arrays():
    for n in (14, 30):
        m, C, K, _ = chain(n)
        pr = window.prepare_window(m, C, K, 300.0).parts[0][1]
        kept = sum(v.nbytes for v in vars(pr).values() if isinstance(v, np.ndarray))
        assert kept <= window._prep_bytes(n, False), n
