"""The window measure from rest: exactness where eigenvectors fail, and long windows."""

import mpmath
import numpy as np
import pytest

import harmonic
from harmonic.assemble import diagonals
from harmonic.engine.products import KINDS, steady_powers
from harmonic.engine.steady import displacement
from harmonic.sweep import model_arrays
from harmonic.engine.window import quadrature_window, window_powers


def mp_window(m, k, c, F0, f, T):
    """RMS of the three products over [0, T] from rest for one mass, by hand at 40 digits.

    z(t) = Im(Z e^{iwt}) + z_tr(t), with z_tr = alpha e^{r1 t} + beta e^{r2 t}
    (r1, r2 the roots of m r^2 + c r + k), or (alpha + beta t) e^{r t} for the
    critically damped double root; alpha, beta make z(0) = z'(0) = 0.
    """
    mpmath.mp.dps = 40
    w = 2 * mpmath.pi * f
    m, k, c, F0 = (mpmath.mpf(x) for x in (m, k, c, F0))
    Z = F0 / (k - w * w * m + 1j * w * c)
    z0, v0 = Z.imag, w * Z.real                       # steady displacement and velocity at t = 0
    disc = c * c - 4 * m * k
    if disc == 0:
        r = -c / (2 * m)
        alpha = -z0
        beta = -v0 - r * alpha

        def transient(t, order):
            e = mpmath.exp(r * t)
            poly = [alpha + beta * t, r * (alpha + beta * t) + beta, r * r * (alpha + beta * t) + 2 * r * beta]
            return poly[order] * e
    else:
        root = mpmath.sqrt(mpmath.mpc(disc))
        r1, r2 = (-c + root) / (2 * m), (-c - root) / (2 * m)
        beta = (-v0 + r1 * z0) / (r2 - r1)
        alpha = -z0 - beta

        def transient(t, order):
            return (alpha * r1**order * mpmath.exp(r1 * t) + beta * r2**order * mpmath.exp(r2 * t)).real

    def z(t, order=0):
        return ((1j * w) ** order * Z * mpmath.expj(w * t)).imag + transient(t, order)

    grid = mpmath.linspace(0, T, int(4 * T * f) + 2)
    products = {"inertia": lambda t: m * z(t, 2) * z(t, 1), "loss": lambda t: c * z(t, 1) ** 2,
                "elasticity": lambda t: k * z(t) * z(t, 1)}
    return {kind: float(mpmath.sqrt(mpmath.quad(lambda t: p(t) ** 2, grid) / T)) for kind, p in products.items()}


@pytest.mark.parametrize("detuning", [0.0, 1e-7, 1e-4])
def test_critically_damped_oscillator(detuning):
    """A repeated (or nearly repeated) eigenvalue: the eigenvector matrix is singular, the result is not."""
    m, k, F0, f, T = 1.0, 1.0e4, 1.0, 10.0, 0.5
    c = 2 * np.sqrt(k * m) * (1 - detuning)
    got = window_powers(np.array([m]), np.array([[c]]), np.array([[k]]), 2 * np.pi * f, np.array([F0]), T)
    assert got["recomputed"]
    expected = mp_window(m, k, c, F0, f, T)
    for kind in KINDS:
        assert got[kind][0] == pytest.approx(expected[kind], rel=1e-12), kind


@pytest.mark.parametrize("variant", harmonic.PAPER)
@pytest.mark.parametrize("freq, T", [(16.0, 300.0), (90.0, 7.3), (1000.0, 1.0), (30.0, 1e6)])
def test_exponential_sums_agree_with_quadrature(variant, freq, T):
    """Two exact methods, eigen-decomposition and expm quadrature, agree on the catalog models."""
    model = harmonic.load(variant)
    m, C, K = model_arrays(model)
    f = np.zeros(model.n)
    f[model.drive_index] = 200.0
    w = 2 * np.pi * freq
    fast = window_powers(m, C, K, w, f, T, return_mean=True)
    assert not fast["recomputed"]
    slow = quadrature_window(m, C, K, w, f, T, return_mean=True)
    for kind in KINDS:
        np.testing.assert_allclose(fast[kind], slow[kind], rtol=2e-12)
        np.testing.assert_allclose(fast[f"{kind}_mean"], slow[f"{kind}_mean"], rtol=1e-11,
                                   atol=1e-12 * np.abs(slow[kind]).max())


def test_million_second_window_is_the_steady_state_to_one_over_T():
    """From T = 1e3 s to 1e6 s the gap to the steady state shrinks exactly like 1/T.

    (Not "the gap is small": at 1 kHz the shoulder's steady motion is so small
    that the start-up transient of the low modes still dominates its inertia
    product after 1e6 s.)
    """
    model = harmonic.load("dong2007-v1")
    m, C, K = model_arrays(model)
    f = np.zeros(model.n)
    f[model.drive_index] = 200.0
    w = 2 * np.pi * np.array([16.0, 90.0, 1000.0])
    Cd, Kd = diagonals(C, K)
    steady = steady_powers(displacement(m, C, K, w, f), w, m, Cd, Kd)
    win = window_powers(m, C, K, w, f, 1e6)
    short = window_powers(m, C, K, w, f, 1e3)
    for kind in KINDS:
        gap_long = np.abs(win[kind] ** 2 / steady[kind] ** 2 - 1)
        gap_short = np.abs(short[kind] ** 2 / steady[kind] ** 2 - 1)
        np.testing.assert_allclose(gap_long * 1e6, gap_short * 1e3, rtol=1e-3, atol=1e-9)


def test_mean_loss_over_a_long_window_is_the_dissipation():
    """Over a long window the mean loss product tends to C_jj |V_j|^2 / 2."""
    model = harmonic.load("iso10068-z")
    m, C, K = model_arrays(model)
    f = np.zeros(model.n)
    f[model.drive_index] = 200.0
    w = 2 * np.pi * 30.0
    V = 1j * w * displacement(m, C, K, w, f)
    win = window_powers(m, C, K, w, f, 1e6, return_mean=True)
    np.testing.assert_allclose(win["loss_mean"], 0.5 * np.diag(C) * np.abs(V) ** 2, rtol=1e-5)
