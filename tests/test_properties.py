"""Tier 2: physical laws over random connected, grounded, passive networks (hypothesis).

Each test states one law.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import frequencies, networks

from harmonic.assemble import diagonals
from harmonic.engine.products import KINDS, steady_powers
from harmonic.engine.steady import displacement
from harmonic.sweep import model_arrays
from harmonic.engine.window import exponential_sums, lyapunov_window, quadrature_window, window_powers
from harmonic.errors import HarmonicError

F0 = 200.0
PROPERTY = settings(max_examples=60, deadline=None)


def setup(model):
    m, C, K = model_arrays(model)
    f = np.zeros(model.n)
    f[model.drive_index] = F0
    return m, C, K, f


@PROPERTY
@given(networks(zero_damping=True), frequencies)
def test_mean_input_power_equals_damper_dissipation(model, freq):
    """First Principle (eq. 2.1) averaged over a period: <F v_drive> = sum_e c_e <(dv_e)^2>."""
    m, C, K, f = setup(model)
    w = 2 * np.pi * freq
    Z = displacement(m, C, K, w, f)
    V = 1j * w * Z
    p_in = 0.5 * np.real(F0 * np.conj(V[model.drive_index]))
    dV = model.incidence() @ V
    p_loss = np.sum(0.5 * model.dampings * np.abs(dV) ** 2)
    # Re(F conj V) is what is left after the reactive part cancels; its rounding scales with |F||V|/2.
    reactive = 0.5 * F0 * np.abs(V[model.drive_index])
    assert p_in == pytest.approx(p_loss, rel=1e-8, abs=1e-13 * reactive)


def _instant_residuals(m, C, K, f, z, v, a, force_t):
    """Row j of the energy equation (3.3)/(3.4), coupling terms included, at each instant.

    m_j a_j v_j + sum_i C_ji v_i v_j + sum_i K_ji z_i v_j - F_j(t) v_j, and the scale of its terms.
    """
    inertia = m * a * v
    damping = (v @ C.T) * v
    elastic = (z @ K.T) * v
    drive = force_t[:, None] * f[None, :] / F0 * v
    residual = inertia + damping + elastic - drive
    scale = np.abs(inertia) + np.abs((np.abs(v) @ np.abs(C).T) * v) + np.abs((np.abs(z) @ np.abs(K).T) * v) + np.abs(drive)
    return residual, scale


@PROPERTY
@given(networks(), frequencies, st.floats(0.0, 1.0))
def test_each_row_of_the_energy_equation_balances_from_rest(model, freq, phase):
    """Every row of eq. 3.3/3.4 holds at sampled instants of the response from rest (transient included)."""
    m, C, K, f = setup(model)
    w = 2 * np.pi * freq
    s, a, _ = exponential_sums(m[None], C[None], K[None], np.array([w]), f[None])
    s, a = s[0], a[0]
    t = np.array([0.0, 0.37, 1.9]) / freq + phase / freq
    e = np.exp(np.outer(t, s))                     # (t, N)
    z, v, acc = ((e * s**p) @ a.T for p in (0, 1, 2))
    assert np.abs(z.imag).max() <= 1e-9 * np.abs(z).max() + 1e-300
    residual, scale = _instant_residuals(m, C, K, f, z.real, v.real, acc.real, F0 * np.sin(w * t))
    assert np.all(np.abs(residual) <= 1e-8 * scale.max())


@PROPERTY
@given(networks(), frequencies, st.floats(0.0, 1.0))
def test_each_row_of_the_energy_equation_balances_in_steady_state(model, freq, phase):
    """Every row of eq. 3.3/3.4 holds at any instant of the periodic response."""
    m, C, K, f = setup(model)
    w = 2 * np.pi * freq
    Z = displacement(m, C, K, w, f)
    t = (np.array([0.0, 0.25, 0.61]) + phase) / freq
    e = np.exp(1j * w * t)[:, None]
    z, v, a = ((Z * (1j * w) ** p * e).imag for p in (0, 1, 2))
    residual, scale = _instant_residuals(m, C, K, f, z, v, a, F0 * np.sin(w * t))
    assert np.all(np.abs(residual) <= 1e-9 * scale.max())


@PROPERTY
@given(networks(), frequencies, st.floats(0.1, 10.0), st.sampled_from([None, 2.5, 40.0]))
def test_all_powers_scale_with_force_squared(model, freq, factor, periods):
    """Powers are quadratic in the force amplitude: P(aF0) = a^2 P(F0), steady and from rest."""
    m, C, K, f = setup(model)
    w = 2 * np.pi * freq
    T = None if periods is None else periods / freq
    Cd, Kd = diagonals(C, K)

    def powers(force):
        if T is None:
            return steady_powers(displacement(m, C, K, w, force), w, m, Cd, Kd)
        return window_powers(m, C, K, w, force, T)

    base, scaled = powers(f), powers(factor * f)
    for kind in KINDS:
        scale = factor**2 * max(base[k].max() for k in KINDS)    # points cut off from the drive carry ~0
        np.testing.assert_allclose(scaled[kind], factor**2 * base[kind], rtol=1e-9, atol=1e-12 * scale)


@PROPERTY
@given(networks(max_points=4), frequencies)
def test_window_tends_to_steady_state_like_one_over_T(model, freq):
    """Over whole periods, T * (mean-square from rest - steady mean-square) tends to a constant."""
    m, C, K, f = setup(model)
    w = 2 * np.pi * freq
    Cd, Kd = diagonals(C, K)
    A = np.block([[np.zeros((model.n, model.n)), np.eye(model.n)], [-K / m[:, None], -C / m[:, None]]])
    decay = np.min(-np.linalg.eigvals(A).real)
    periods = np.ceil(60.0 / decay * freq)        # the transient has decayed by e^-60 at T1
    T1, T2 = periods / freq, 2 * periods / freq
    steady = steady_powers(displacement(m, C, K, w, f), w, m, Cd, Kd)
    p1, p2 = window_powers(m, C, K, w, f, T1), window_powers(m, C, K, w, f, T2)
    for kind in KINDS:
        ss = steady[kind] ** 2
        gap1, gap2 = T1 * (p1[kind] ** 2 - ss), T2 * (p2[kind] ** 2 - ss)
        resolvable = np.abs(gap1) > 1e-6 * T1 * ss   # the gap must stand well above rounding
        np.testing.assert_allclose(gap2[resolvable], gap1[resolvable], rtol=2e-3)
        assert np.all(np.abs(p2[kind] ** 2 - ss) <= np.abs(p1[kind] ** 2 - ss) + 1e-12 * ss)


def _signal_by_expm(m, C, K, f, w, T, panels, x):
    """z, v, a of the response from rest at the Gauss nodes ``x`` of ``panels`` equal panels of [0, T].

    The transient state by the matrix exponential (no eigenvectors): ``e^{A tau_i}`` at the nodes of
    one panel, carried from panel to panel by ``e^{A h}`` (``panels`` products, rounding ~ panels * eps,
    far below the test's 1e-8). Rows of the result: panel by panel, node by node (times ``t``).
    """
    n = m.size
    Z = np.linalg.solve(K - w * w * np.diag(m) + 1j * w * C, f.astype(complex))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K / m[:, None], -C / m[:, None]]])
    h = T / panels
    tau = h * (x + 1) / 2
    step, inside = scipy.linalg.expm(A * h), scipy.linalg.expm(A * tau[:, None, None])
    starts = np.empty((panels, 2 * n))
    starts[0] = -np.concatenate([Z.imag, w * Z.real])
    for p in range(1, panels):
        starts[p] = step @ starts[p - 1]
    xs = np.einsum("iab,pb->pia", inside, starts).reshape(-1, 2 * n)     # transient state (t, 2n)
    t = (h * np.arange(panels)[:, None] + tau).ravel()
    e = np.exp(1j * w * t)[:, None]
    z = (Z * e).imag + xs[:, :n]
    v = (1j * w * Z * e).imag + xs[:, n:]
    a = (f * np.sin(w * t)[:, None] - v @ C.T - z @ K.T) / m
    return t, z, v, a


@settings(max_examples=15, deadline=None)
@given(networks(max_points=3), st.floats(1.0, 4.0), frequencies)
def test_window_matches_quadrature_of_the_time_signal(model, periods, freq):
    """For a short window, the closed form equals Gauss-Legendre quadrature of the signal on a fine grid."""
    m, C, K, f = setup(model)
    w = 2 * np.pi * freq
    Cd, Kd = diagonals(C, K)
    A = np.block([[np.zeros((model.n, model.n)), np.eye(model.n)], [-K / m[:, None], -C / m[:, None]]])
    fastest = max(np.abs(np.linalg.eigvals(A)).max(), w)
    T = periods / freq
    panels = int(np.clip(np.ceil(T * fastest / 2.0), 4, 2000))
    x, wq = np.polynomial.legendre.leggauss(20)
    weights = np.tile(T / panels * wq / 2, panels)
    t, z, v, a = _signal_by_expm(m, C, K, f, w, T, panels, x)
    expected = {"inertia": m * a * v, "loss": Cd * v * v, "elasticity": Kd * z * v}
    got = window_powers(m, C, K, w, f, T)
    for kind, p in expected.items():
        rms = np.sqrt(weights @ p**2 / T)
        np.testing.assert_allclose(got[kind], rms, rtol=1e-8, atol=1e-9 * rms.max())


@PROPERTY
@given(networks(), frequencies, st.data())
def test_reciprocity(model, freq, data):
    """Maxwell-Betti: the displacement at i due to a force at j equals that at j due to the force at i."""
    m, C, K, _ = setup(model)
    i = data.draw(st.integers(0, model.n - 1))
    j = data.draw(st.integers(0, model.n - 1))
    w = 2 * np.pi * freq
    fi, fj = np.eye(model.n)[i], np.eye(model.n)[j]
    Zi, Zj = displacement(m, C, K, w, fi), displacement(m, C, K, w, fj)
    assert Zj[i] == pytest.approx(Zi[j], rel=1e-9, abs=1e-300)


@settings(max_examples=20, deadline=None)
@given(networks(max_points=3), frequencies, st.floats(0.0, 6.0))
def test_window_works_at_every_length_and_agrees_with_the_eigenvector_free_method(model, freq, decades):
    """Every T from a few periods to 1e6 s works on every network and equals an eigenvector-free method.

    The reference is the Gauss-Legendre quadrature where it is affordable (exact to rounding),
    else the Sylvester/Lyapunov form (normwise: about 1e-8 of the largest power on stiff,
    lightly damped networks).
    """
    m, C, K, f = setup(model)
    w = 2 * np.pi * freq
    T = min(1e6, 3.0 / freq * 10.0**decades)
    got = window_powers(m, C, K, w, f, T, return_mean=True)
    try:
        # up to 2e5 panels (about 1 s): stiff, lightly damped networks over a few hundred periods stay on the
        # exact reference; the Lyapunov form lost 2e-4 (AVX-512) to 3e-3 (x86-64-v2) there (tests/test_window.py)
        slow, rtol, atol = quadrature_window(m, C, K, w, f, T, max_panels=200_000), 1e-10, 1e-12
    except HarmonicError:
        try:
            slow, rtol, atol = lyapunov_window(m, C, K, w, f, T), 1e-5, 1e-7
        except HarmonicError as e:          # it refuses an ill-conditioned network: no affordable reference
            assert "Lyapunov form loses digits" in str(e)
            slow = None
    for kind in KINDS:
        assert np.all(np.isfinite(got[kind])) and np.all(got[kind] >= 0)
        if slow is not None:
            np.testing.assert_allclose(got[kind], slow[kind], rtol=rtol, atol=atol * got[kind].max())
