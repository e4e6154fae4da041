"""The window measure's shortcuts give the numbers of the plain contraction.

Each shortcut of ``harmonic.engine.window`` is switched off in turn (monkeypatched)
and the result compared with the shortcut's: the conjugate-symmetric half of the
quadruples, the decayed kernels ``-1/x``, and the chunks writing into reused buffers.
"""

import numpy as np
import pytest

import harmonic.engine.window as window
from harmonic.engine.products import KINDS
from test_window import _paper as _model

W = 2 * np.pi * np.geomspace(1.0, 1000.0, 41)


def _overdamped():
    """Two points, damping far above critical: all four eigenvalues real (every quadruple its own conjugate)."""
    m = np.array([1.0, 0.5])
    C = np.array([[900.0, -300.0], [-300.0, 300.0]])
    K = np.array([[3e3, -1e3], [-1e3, 1e3]])
    return m, C, K, np.array([0.0, 50.0])


def _powers(m, C, K, f, T):
    return window.window_powers(m, C, K, W, f, T, return_mean=True)


def _close(a, b, rtol):
    for key in KINDS:
        np.testing.assert_allclose(a[key], b[key], rtol=rtol, atol=0, err_msg=key)
        scale = np.abs(b[key]).max(axis=-1, keepdims=True)
        assert np.all(np.abs(a[f"{key}_mean"] - b[f"{key}_mean"]) <= rtol * scale), key
    assert np.array_equal(a["recomputed"], b["recomputed"])


@pytest.mark.parametrize("name", ["dong2007-v1", "iso10068-x"])
@pytest.mark.parametrize("T", [0.3, 7.3, 300.0])
def test_half_of_the_quadruples_by_conjugate_symmetry(monkeypatch, name, T):
    m, C, K, f = _model(name)
    pr = window.prepare_window(m, C, K, T).parts[0][1]
    assert pr.compact and pr.q0.size < pr.quad.shape[1] < 2.1 * pr.q0.size
    fast = _powers(m, C, K, f, T)
    monkeypatch.setattr(window, "_conjugate_half", lambda lam, quad: None)
    assert window.prepare_window(m, C, K, T).parts[0][1].q0.size == pr.quad.shape[1]
    # Both sides are exponential sums over the quadruples, in another order and grouping (pairs summed as twice
    # one): their rounding errors differ. Each is within window.TOLERANCE (1e-11, the rounding-error bound
    # eps * S^2 its guard enforces; above it the element is recomputed exactly) of the exact value, so they
    # agree within twice that. The bound is reached where the window is short: at T = 0.3 s on dong2007-v1
    # the two differ by 1e-13 here and by 4.9e-13 on an AVX2 CPU. A wrong weight or a lost quadruple is O(1).
    _close(fast, _powers(m, C, K, f, T), 2 * window.TOLERANCE)


def test_real_eigenvalues_keep_every_quadruple_once():
    m, C, K, f = _overdamped()
    pr = window.prepare_window(m, C, K, 2.0).parts[0][1]
    assert np.all(pr.lam.imag == 0)
    kept, weight = window._conjugate_half(pr.lam, pr.quad)
    assert kept.size == pr.quad.shape[1] and np.all(weight == 1.0)
    q = window.quadrature_window(m, C, K, W[10], f, 2.0)
    got = window.window_powers(m, C, K, W[10], f, 2.0)
    for key in KINDS:
        np.testing.assert_allclose(got[key], q[key], rtol=1e-12)


def test_conjugate_pairs_differing_between_models_keep_every_quadruple():
    lam = np.array([[-1 + 2j, -1 - 2j, -3.0, -4.0], [-1.0, -2.0, -3 + 1j, -3 - 1j]])
    assert window._conjugate_half(lam, window._multisets(4, 4)) is None
    kept, weight = window._conjugate_half(lam[:1], window._multisets(4, 4))
    assert 2 * kept.size > window._multisets(4, 4).shape[1] and set(np.unique(weight)) == {1.0, 2.0}


@pytest.mark.parametrize("T", [0.3, 7.3, 300.0, 1e6])
def test_decayed_kernels_are_the_shifted_kernels(monkeypatch, T):
    m, C, K, f = _model("iso10068-z")
    fast = _powers(m, C, K, f, T)
    monkeypatch.setattr(window, "_live", lambda e: None)
    _close(fast, _powers(m, C, K, f, T), 1e-15)


def test_kernel_of_decayed_columns_is_minus_one_over_x():
    x = np.array([[-3.0 + 40j, -2.0 - 1e-3j, 1e-9 + 2e-9j]])
    e_mu = np.array([[0.0, 0.0, np.exp(1e-9 + 2e-9j)]])
    got = window._kernel(np.ones((1, 1)), e_mu, x, window._live(np.concatenate([e_mu, np.zeros((1, 2))], 1))[:1])
    np.testing.assert_array_equal(got[0, :2], -1.0 / x[0, :2])
    np.testing.assert_allclose(got[0, 2], window.phi(x[0, 2]), rtol=1e-15)


@pytest.mark.parametrize("name", ["dong2007-v3", "iso10068-y"])
def test_chunks_with_reused_buffers_give_one_chunks_numbers(monkeypatch, name):
    m, C, K, f = _model(name)
    monkeypatch.setattr(window, "CHUNK_BYTES", 1)             # 16 frequencies per chunk, buffers reused
    small = _powers(m, C, K, f, 300.0)
    again = _powers(m, C, K, f, 300.0)
    monkeypatch.setattr(window, "CHUNK_BYTES", 10**9)         # one chunk
    _close(small, _powers(m, C, K, f, 300.0), 1e-14)
    for key in small:
        np.testing.assert_array_equal(small[key], again[key])


def test_workspace_hands_back_the_same_memory():
    ws = window._Workspace()
    a = ws.get("a", (2, 3))
    b = ws.get("a", (3, 2))
    assert np.shares_memory(a, b) and b.shape == (3, 2)
    c = ws.get("a", (4, 4))                                     # larger: a new buffer
    assert c.shape == (4, 4) and not np.shares_memory(a, c)


def test_batch_of_models_with_different_pairings_gives_each_models_own_numbers():
    """An overdamped and an underdamped model in one batch: each halved as in its own call."""
    m, C, K, f = _overdamped()
    m2, C2, K2 = m, C / 30.0, K                                  # same pattern, underdamped
    assert window._conjugate_half(window._eig(m2[None], C2[None], K2[None])[0], window._multisets(4, 4))[0].size < 70
    got = window.window_powers(np.stack([m, m2])[:, None], np.stack([C, C2])[:, None], np.stack([K, K2])[:, None],
                               W[None, :], f, 300.0)
    for b, (mb, Cb, Kb) in enumerate(((m, C, K), (m2, C2, K2))):
        own = window.window_powers(mb, Cb, Kb, W, f, 300.0)
        for key in KINDS:
            np.testing.assert_array_equal(got[key][b], own[key], err_msg=key)          # the same arithmetic


@pytest.mark.parametrize("T", [0.3, 300.0])
def test_pair_kernel_sums_are_the_plain_complex_contraction(T):
    """The large models' P1 P2 kernel (blocks of eigenvalues, decayed columns -1/x in real arithmetic)
    is the product of W_P phi((iw + l_k + sigma_P) T) with Rsym, as written."""
    from validation.bench.window import chain

    m, C, K, _ = chain(14)
    pr = window.prepare_window(m, C, K, T).parts[0][1]
    assert not pr.compact and (pr.live3.size < pr.I.size) == (T > 1)
    rng = np.random.default_rng(3)
    Wm = rng.standard_normal((1, 5, pr.I.size)) + 1j * rng.standard_normal((1, 5, pr.I.size))
    wT = W[None, ::10] * T
    e1 = np.exp(1j * wT)[..., None]
    got = window._pair_kernel_sums(pr, Wm, wT, e1, window._Workspace())
    E = window.phi(pr.mu3T[:, None] + 1j * wT[..., None, None])               # (1, F, N, P)
    ref = np.einsum("bfkp,bpr->bfkr", Wm[:, :, None, :] * E, pr.pairT[:, :, :pr.alpha.shape[1]])
    scale = np.einsum("bfkp,bpr->bfkr", np.abs(Wm[:, :, None, :] * E), np.abs(pr.pairT[:, :, :pr.alpha.shape[1]]))
    assert np.all(np.abs(got - ref) <= 1e-14 * scale)        # rounding of sums of P terms (eps S, Cauchy-Schwarz aside)
