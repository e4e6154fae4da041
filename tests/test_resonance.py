"""Resonances with little or no damping: exact against a 40+-digit reference, or refused in one line.

The case: two masses (2 kg arm on 1000 N/m to the ground, 0.5 kg hand on 4000 N/m, a damper c on each
element), the 6 kg tool on the hand, driven at the first undamped natural frequency by 200 N;
window T = 2 s from rest. c = 10 (well damped), 1e-4, 1e-6 (nearly undamped), 0 (undamped, exactly
on the eigenfrequency). The reference (tests/mpref.py) diagonalises the system in mpmath and
integrates the exponential sums in closed form; nothing of harmonic's engine.
"""

import math

import mpmath as mp
import numpy as np
import pytest

import harmonic
from harmonic import Element, HarmonicError, Model, Point
from harmonic.excitation import PulseTrain, RandomBands, Sine
from harmonic.sweep import model_arrays

import mpref

T = 2.0
F0 = 200.0


def two(c):
    return Model(name="two", id="two", drive="z2", tool_mass=6.0,
                 points=(Point("z1", "arm", 2.0, "shoulder-arm"), Point("z2", "hand", 0.5, "hand-tool")),
                 elements=(Element(("ground", "z1"), k=1000.0, c=c), Element(("z1", "z2"), k=4000.0, c=c)))


def first_mode(model):
    m, C, K = model_arrays(model)
    s = np.diag(m ** -0.5)
    return math.sqrt(np.linalg.eigvalsh(s @ K @ s)[0]) / (2 * math.pi)


@pytest.fixture(scope="module", params=[10.0, 1e-4, 1e-6, 0.0], ids=lambda c: f"c={c:g}")
def case(request):
    c = request.param
    model = two(c)
    f = first_mode(model)
    m, C, K = model_arrays(model)
    ref = mpref.sine_window((m.tolist(), C.tolist(), K.tolist()), model.drive_index, F0, 2 * math.pi * f, T,
                            dps=60 if c else 100)         # c = 0: the terms cancel over ~64 digits
    return c, model, f, ref


def _rel(x, ref):
    ref = np.array([float(mp.re(r)) for r in np.atleast_1d(ref)])
    return float(np.max(np.abs(np.atleast_1d(x) / ref - 1)))


def test_window_from_rest_at_a_light_or_no_damping_resonance(case):
    c, model, f, ref = case
    ds = harmonic.respond(model, Sine(f, F0), window=T)
    for k in ("a_rms", "a_hw", "input_power"):
        assert _rel(float(ds[k].squeeze()), ref[k]) < 1e-10, k
    for k in ("inertia", "elasticity") + (("loss",) if c else ()):
        assert _rel(ds[k].values.ravel()[:2], ref[k]) < 1e-10, k
    if c == 0:
        assert np.all(ds.loss.values.ravel()[:2] == 0)


def test_sweep_window_at_the_resonance(case):
    c, model, f, ref = case
    sw = harmonic.sweep(model, [f], window=T, force=F0)
    for k in ("inertia", "elasticity") + (("loss",) if c else ()):
        assert _rel(sw[k].values.ravel()[:2], ref[k]) < 1e-10, k


def test_the_steady_state_at_an_undamped_resonance_is_refused():
    model = two(0.0)
    f = first_mode(model)
    with pytest.raises(HarmonicError, match=r"'two': no periodic steady state: the mode at 1\.608\d* Hz \(damping "
                                            r"ratio .*\) is resonant with harmonic 1"):
        harmonic.respond(model, Sine(f, F0))
    with pytest.raises(HarmonicError, match="resonant with harmonic 3"):      # a pulse train's third harmonic
        harmonic.respond(model, PulseTrain(500.0, f / 3, 0.05))
    ok = harmonic.respond(two(10.0), Sine(f, F0))                             # damped: the ordinary closed form
    assert np.isfinite(float(ok.total.squeeze()))


def _band_reference(model, lo, hi, S, dps=20):
    """E[a_d^2] and E[F v_d] of a random force band by mpmath quadrature of |H|^2, cut at the peak."""
    m, C, K = model_arrays(model)
    d = model.drive_index
    n = model.n
    assert n == 2
    with mp.workdps(dps):
        Km, Cm, mm = ([[mp.mpf(x) for x in row] for row in K], [[mp.mpf(x) for x in row] for row in C],
                      [mp.mpf(x) for x in m])

        def H(f):                                  # Cramer's rule on the 2x2 dynamic stiffness
            w = 2 * mp.pi * f
            D = [[Km[i][j] - (w * w * mm[i] if i == j else 0) + 1j * w * Cm[i][j] for j in range(2)]
                 for i in range(2)]
            return w, D[1 - d][1 - d] / (D[0][0] * D[1][1] - D[0][1] * D[1][0])
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-K / m[:, None], -C / m[:, None]]])
        lam = np.linalg.eigvals(A)
        pts = {mp.mpf(lo), mp.mpf(hi)}
        for l_ in lam[lam.imag > 0]:
            fk, bw = l_.imag / (2 * np.pi), max(-l_.real / (2 * np.pi), 1e-12)
            for s in (-1e3, -10, -1, 0, 1, 10, 1e3):
                if lo < fk + s * bw < hi:
                    pts.add(mp.mpf(fk + s * bw))
        pts = sorted(pts)
        acc = mp.quad(lambda f: abs(H(f)[0] ** 2 * H(f)[1]) ** 2, pts)
        inp = mp.quad(lambda f: -H(f)[0] * mp.im(H(f)[1]), pts)
        return float(mp.sqrt(S * acc)), float(S * inp)


@pytest.mark.parametrize("c", [1e-2, 1e-6])
def test_random_band_over_a_nearly_undamped_mode(c):
    model = two(c)
    ds = harmonic.respond(model, RandomBands([(1.0, 3.0, 100.0)]))
    a_rms, inp = _band_reference(model, 1.0, 3.0, 100.0)
    assert abs(float(ds.a_rms.squeeze()) / a_rms - 1) < 1e-10
    assert abs(float(ds.input_power.squeeze()) / inp - 1) < 1e-10
    assert float(ds.integration_error.squeeze()) <= 1e-11


def test_random_band_over_an_undamped_mode_is_refused():
    with pytest.raises(HarmonicError, match=r"'two': the random band 1-3 Hz covers the undamped mode at 1\.608\d* Hz"):
        harmonic.respond(two(0.0), RandomBands([(1.0, 3.0, 100.0)]))


def test_an_integration_error_above_the_tolerance_is_an_error(monkeypatch):
    """A prescribed acceleration over a lightly damped mode of the clamped system (integrated adaptively):
    when the adaptive rule stops short of the tolerance, one line naming the mode and its damping, not a
    variable; far below its reach the band is refused at once."""
    import functools

    import importlib

    respond_module = importlib.import_module("harmonic.respond")

    fc = math.sqrt(5000.0 / 2.0) / (2 * math.pi)            # the arm alone, hand held: (1000 + 4000) / 2 kg
    band = RandomBands([(fc - 1, fc + 1, 1.0)], quantity="acceleration")
    ok = harmonic.respond(two(1e-4), band)
    assert float(ok.integration_error.squeeze()) <= 1e-11
    short = functools.partial(respond_module.band_integrals, max_passes=3)
    monkeypatch.setattr(respond_module, "band_integrals", short)
    with pytest.raises(HarmonicError, match=r"reach only .* relative \(documented 1e-11\); the lightest-damped "
                                            r"mode \(drive point held\) is at 7\.95\d* Hz, damping ratio 1e-06"):
        harmonic.respond(two(1e-4), band)
    monkeypatch.undo()
    with pytest.raises(HarmonicError, match=r"covers the mode \(drive point held\) at 7\.95\d* Hz, damping ratio "
                                            r"1e-08, below 1e-07"):
        harmonic.respond(two(1e-6), band)


def test_a_hw_over_a_window_and_force_rms():
    """Issue 21.3: a_hw over a window to 1e-10 (the Wh filter's states kept at the input's scale), and
    force_rms the dynamic force in every measure."""
    from harmonic.sweep import resolve_variants

    model = resolve_variants("dong2007-v2", tool_mass=6.0)[0]
    m, C, K = model_arrays(model)
    ref = mpref.sine_window((m.tolist(), C.tolist(), K.tolist()), model.drive_index, F0, 2 * math.pi * 16.0, 0.2,
                            dps=40, powers=False)
    ds = harmonic.respond(model, Sine(16.0, F0), window=0.2)
    for k in ("a_hw", "a_rms", "input_power"):
        assert _rel(float(ds[k].squeeze()), ref[k]) < 1e-10, k
    w = 2 * math.pi * 16.0                            # mean of F0^2 sin^2(w t) over [0, T]
    exact = F0 * math.sqrt(0.5 * (1 - math.sin(2 * w * 0.2) / (2 * w * 0.2)))
    assert abs(float(ds.force_rms.squeeze()) / exact - 1) < 1e-13
    from harmonic.excitation import Periodic

    e = Periodic(25.0, {1: 80.0}, mean=60.0)
    for static in (False, True):
        for window in (None, 0.4):                                                    # whole periods
            got = float(harmonic.respond(model, e, static=static, window=window).force_rms.squeeze())
            assert abs(got / (80.0 / math.sqrt(2)) - 1) < 1e-12, (static, window)
