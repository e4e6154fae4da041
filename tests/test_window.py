"""The window measure from rest: exactness where eigenvectors fail, and long windows."""

import functools

import mpmath
import numpy as np
import pytest

import harmonic
from harmonic.assemble import diagonals
from harmonic.engine.products import KINDS, steady_powers
from harmonic.engine.steady import displacement
from harmonic.sweep import model_arrays
from harmonic.engine.window import FLOOR, TOLERANCE, lyapunov_window, prepare_window, quadrature_window, window_powers


@functools.lru_cache(maxsize=None)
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


# ----------------------------------------------------------------------------- structure, reuse, fallback
def _paper(name):
    """(m, C, K, f) of a catalog model, 200 N on the drive point."""
    model = harmonic.load(name)
    m, C, K = model_arrays(model)
    f = np.zeros(model.n)
    f[model.drive_index] = 200.0
    return m, C, K, f


def _cut_off_network():
    """The network of ``test_properties.py --hypothesis-seed=1``: p2 hangs from the ground only, the drive on p1."""
    pts = tuple(harmonic.Point(p, p, mass) for p, mass in (("p1", 1.0), ("p2", 1.0), ("p3", 0.1)))
    els = (harmonic.Element(("ground", "p1"), k=100.0, c=10.0), harmonic.Element(("ground", "p2"), k=100.0, c=10.0),
           harmonic.Element(("p1", "p3"), k=100.0, c=1000.0))
    model = harmonic.Model(name="cut", id="cut", drive="p1", points=pts, elements=els, tool_mass=0.0)
    m, C, K = model_arrays(model)
    f = np.zeros(3)
    f[0] = 200.0
    return m, C, K, f


@pytest.mark.parametrize("T", [600.0, 1e6])
def test_point_cut_off_from_the_drive_is_exactly_at_rest(T):
    """A point with no path to the force has exactly zero response; the others are those of the rest alone."""
    m, C, K, f = _cut_off_network()
    w = 2 * np.pi * np.array([1.0, 7.0, 300.0])
    got = window_powers(m, C, K, w, f, T, return_mean=True)
    keep = np.array([0, 2])
    alone = window_powers(m[keep], C[np.ix_(keep, keep)], K[np.ix_(keep, keep)], w, f[keep], T, return_mean=True)
    assert not got["recomputed"].any()
    assert np.all(got["displacement"][:, 1] == 0)
    for kind in KINDS:
        assert np.all(got[kind][:, 1] == 0.0) and np.all(got[f"{kind}_mean"][:, 1] == 0.0)
        np.testing.assert_array_equal(got[kind][:, keep], alone[kind])
    # the rest against the eigenvector-free method (the quadrature would need millions of panels here)
    slow = lyapunov_window(m[keep], C[np.ix_(keep, keep)], K[np.ix_(keep, keep)], w[1], f[keep], T)
    for kind in KINDS:
        np.testing.assert_allclose(alone[kind][1], slow[kind], rtol=1e-8)


def test_refusal_prints_plain_numbers():
    m, C, K, f = _cut_off_network()
    with pytest.raises(harmonic.HarmonicError, match=r"T = 600 s needs \d+ quadrature panels") as err:
        quadrature_window(m, C, K, 2 * np.pi, f, np.float64(600.0), max_panels=1000)
    assert "np." not in str(err.value)
    with pytest.raises(harmonic.HarmonicError, match=r"T must be > 0 and finite, got -1$"):
        window_powers(m, C, K, 2 * np.pi, f, np.float64(-1.0))


def test_prepared_model_is_reused_and_equals_window_powers():
    m, C, K, f = _paper("dong2007-v2")
    w = 2 * np.pi * np.geomspace(5.0, 500.0, 7)
    prepared = prepare_window(m, C, K, 300.0)
    a = prepared.powers(w, f, return_mean=True)
    b = window_powers(m, C, K, w, f, 300.0, return_mean=True)
    for key in (*KINDS, "loss_mean", "displacement"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-14, atol=0)
    c = prepared.powers(w[::-1], 2 * f)                          # any forcing on the same model and T
    np.testing.assert_allclose(c["loss"], 4 * b["loss"][::-1], rtol=1e-12)


def test_both_contractions_and_any_chunking_agree():
    """Compact (triples, quadruples) and pair-kernel contractions, and tiny memory budgets, give the same numbers."""
    m, C, K, f = _paper("dong2007-v4")
    w = 2 * np.pi * np.geomspace(2.0, 2000.0, 9)
    for T in (0.3, 300.0):
        ref = prepare_window(m, C, K, T).powers(w, f, return_mean=True)
        small = prepare_window(m, C, K, T, budget=20_000)       # pair-kernel path, one frequency per chunk
        assert not small.parts[0][1].compact and prepare_window(m, C, K, T).parts[0][1].compact
        got = small.powers(w, f, return_mean=True)
        for key in (*KINDS, *(f"{k}_mean" for k in KINDS)):
            scale = np.abs(ref[key.replace("_mean", "")]).max(axis=1, keepdims=True)
            assert np.all(np.abs(got[key] - ref[key]) <= 1e-12 * np.abs(ref[key]) + 1e-13 * scale), key


def test_batched_models_broadcast_against_frequencies():
    """Per-sample models (a study) broadcast against frequencies: the same as one call per model."""
    m, C, K, f = _paper("iso10068-z")
    scale = np.array([0.5, 1.0, 3.0])[:, None]
    ms, Cs = m[None, None, :] * scale[..., None], C[None, None] * scale[..., None, None]
    w = 2 * np.pi * np.array([10.0, 40.0, 160.0, 640.0])
    got = window_powers(ms, Cs, K, w, f, 30.0)
    assert got["loss"].shape == (3, 4, 3)
    for i in range(3):
        one = window_powers(ms[i, 0], Cs[i, 0], K, w, f, 30.0)
        for kind in KINDS:
            np.testing.assert_allclose(got[kind][i], one[kind], rtol=1e-13)


@pytest.mark.parametrize("T", [0.5, 40.0])
def test_nearly_repeated_modes_of_a_network_go_to_an_exact_method(T):
    """Two nearly identical, weakly coupled branches: nearly repeated eigenvalues; the result stays exact."""
    m = np.array([1.0, 1.0, 2.0])
    k, c, eps = 1e4, 3.0, 1e-9
    K = np.array([[k + eps, -eps, 0.0], [-eps, k + eps, 0.0], [0.0, 0.0, 2 * k]])
    C = np.array([[c, 0.0, 0.0], [0.0, c * (1 + 1e-12), 0.0], [0.0, 0.0, c]])
    K[0, 2] = K[2, 0] = -10.0
    K[0, 0] += 10.0
    K[2, 2] += 10.0
    f = np.array([1.0, 0.0, 0.0])
    w = 2 * np.pi * 15.0
    got = window_powers(m, C, K, w, f, T, return_mean=True)
    ref = quadrature_window(m, C, K, w, f, T, return_mean=True)
    lyap = lyapunov_window(m, C, K, w, f, T, return_mean=True)
    for kind in KINDS:
        # the weakly coupled point (1e-24 of the largest power, below FLOOR) to TOLERANCE * FLOOR; the others to
        # relative TOLERANCE (1e-11: the rounding-error bound the window measure's guard enforces; the quadrature
        # reference is exact to rounding, 1e-14); was 1e-12, which the third point missed by 1.5e-12 on x86-64-v2
        floor = FLOOR * ref[kind].max()
        assert np.all(np.abs(got[kind] - ref[kind]) <= TOLERANCE * np.maximum(ref[kind], floor)), kind
        np.testing.assert_allclose(lyap[kind], ref[kind], rtol=1e-9, atol=1e-12 * ref[kind].max())


def test_lyapunov_method_on_a_stiff_lightly_damped_network_is_exact_or_refused():
    """Found by the window property test: 1 Hz, T = 300 s, a 1e5 N/m spring to a 100 kg mass; the exact
    quadrature and the window measure agree to 1e-14. The Lyapunov form's pair-product equation is ill
    conditioned here (normwise backward stable, 2e-6 of the largest inertia power off, platform-dependent):
    it never returns that, it refuses in one line naming the condition."""
    m = np.array([1.0, 1.0, 100.0])
    C = np.array([[2.0, 0.0, -1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 1.0]])
    K = np.array([[1e5 + 100.0, 0.0, -1e5], [0.0, 100.0, 0.0], [-1e5, 0.0, 1e5]])
    f, w, T = np.array([1.0, 0.0, 0.0]), 2 * np.pi, 300.0
    ref = quadrature_window(m, C, K, w, f, T, max_panels=200_000)
    for kind in KINDS:
        np.testing.assert_allclose(window_powers(m, C, K, w, f, T)[kind], ref[kind], rtol=1e-11, atol=0)
    try:
        lyap = lyapunov_window(m, C, K, w, f, T)
    except harmonic.HarmonicError as e:
        assert "Lyapunov form loses digits" in str(e) and "T = 300 s" in str(e) and "\n" not in str(e)
    else:                                       # a machine whose rounding happens to agree: then it is right
        for kind in KINDS:
            np.testing.assert_allclose(lyap[kind], ref[kind], rtol=0, atol=1e-8 * ref[kind].max())


def test_the_lyapunov_check_passes_where_the_form_is_accurate():
    """On the catalog's models the reordered solve agrees to 1e-11 and the result to the eigenvector method's 1e-8."""
    from harmonic.sweep import resolve_variants

    for model in resolve_variants("dong2007-v2,iso10068-z", tool_mass=6.0):
        m, C, K = model_arrays(model)
        f = np.zeros(m.size)
        f[model.drive_index] = 200.0
        w, T = 2 * np.pi * 16.0, 2.0
        ref, lyap = window_powers(m, C, K, w, f, T), lyapunov_window(m, C, K, w, f, T)
        for kind in KINDS:
            np.testing.assert_allclose(lyap[kind], ref[kind], rtol=0, atol=1e-8 * ref[kind].max())


def test_lyapunov_method_on_the_critically_damped_oscillator_at_long_windows():
    """The bounded fallback is exact for a defective eigenvalue at any T (here against the mpmath reference)."""
    m, k, F0, f = 1.0, 1.0e4, 1.0, 10.0
    c = 2 * np.sqrt(k * m) * (1 - 0.0)
    got = lyapunov_window(np.array([m]), np.array([[c]]), np.array([[k]]), 2 * np.pi * f, np.array([F0]), 0.5)
    expected = mp_window(m, k, c, F0, f, 0.5)                    # cached: the same case as above
    for kind in KINDS:
        assert got[kind][0] == pytest.approx(expected[kind], rel=1e-12), kind
    # and the guard sends a long window of it to the bounded method (the quadrature would refuse 1e6 s)
    long = window_powers(np.array([m]), np.array([[c]]), np.array([[k]]), 2 * np.pi * f, np.array([F0]), 1e6)
    assert long["recomputed"] and np.all(np.isfinite([long[kind] for kind in KINDS]))
