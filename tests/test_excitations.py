"""Excitations: analytic Fourier series of the pulse shapes, sampling, validation (issue 12 items 1, 7, 8)."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from harmonic.errors import HarmonicError
from harmonic.excitation import Periodic, PulseTrain, RandomBands, Sine, expand


def _fourier(pulse: PulseTrain, k: int) -> complex:
    """F_k = (2i/T) int_0^T F(t) e^{-ik w0 t} dt by adaptive quadrature over the pulse (independent of the code)."""
    T, w = 1 / pulse.rate, pulse.width
    shape = {"half-sine": lambda t: pulse.peak * math.sin(math.pi * t / w),
             "rectangular": lambda t: pulse.peak,
             "triangular": lambda t: pulse.peak * (1 - abs(2 * t / w - 1))}[pulse.shape]
    w0 = 2 * math.pi / T
    pts = [w / 2] if pulse.shape == "triangular" else None
    re = quad(lambda t: shape(t) * math.cos(k * w0 * t), 0, w, points=pts, epsabs=1e-14 * pulse.peak * w, epsrel=1e-12, limit=400)[0]
    im = quad(lambda t: -shape(t) * math.sin(k * w0 * t), 0, w, points=pts, epsabs=1e-14 * pulse.peak * w, epsrel=1e-12, limit=400)[0]
    return 2j / T * complex(re, im)


@pytest.mark.parametrize("shape", ["half-sine", "rectangular", "triangular"])
@pytest.mark.parametrize("rate,width", [(30.0, 4e-3), (20.0, 1e-2), (10.0, 0.025)])   # d = 0.25: k = 2 at phi = pi
def test_pulse_harmonics_against_the_fourier_integral(shape, rate, width):
    p = PulseTrain(500.0, rate, width, shape=shape, harmonics=12)
    k, F = p.coefficients()
    ref = np.array([_fourier(p, int(j)) for j in k])
    scale = np.abs(ref).max()
    np.testing.assert_allclose(F, ref, rtol=0, atol=1e-11 * scale)
    T = 1 / rate
    mean = quad(lambda t: float(p.waveform(t)), 0, width, epsabs=0, epsrel=1e-13, points=[width / 2])[0] / T
    assert abs(p.mean - mean) <= 1e-12 * p.peak


@pytest.mark.parametrize("shape", ["half-sine", "rectangular", "triangular"])
def test_pulse_series_sums_to_the_waveform(shape):
    """The truncated series converges to the waveform (rectangular: away from the jumps)."""
    p = PulseTrain(1.0, 10.0, 0.03, shape=shape, harmonics=4000)
    k, F = p.coefficients()
    t = np.array([0.0075, 0.015, 0.05, 0.08])
    series = p.mean + np.imag(F[None, :] * np.exp(1j * 2 * np.pi * 10.0 * np.outer(t, k))).sum(axis=1)
    tol = {"rectangular": 2e-3, "triangular": 5e-4, "half-sine": 1e-4}[shape]   # jumps, kinks: O(1/H)
    np.testing.assert_allclose(series, p.waveform(t), atol=tol)


def test_from_samples_recovers_a_trigonometric_polynomial():
    k = np.arange(1, 6)
    F = np.array([3 + 1j, -2j, 0.5, 0.25 - 0.25j, 1e-3])
    t = np.arange(32) / 32
    x = 7.0 + np.imag(F[None, :] * np.exp(2j * np.pi * np.outer(t, k))).sum(axis=1)
    p = Periodic.from_samples(x, 50.0, harmonics=5)
    np.testing.assert_allclose(p.coefficients()[1], F, rtol=0, atol=1e-14)
    assert abs(p.mean - 7.0) < 1e-14
    a = Periodic.from_samples(x, 50.0, harmonics=5, quantity="acceleration")
    assert a.mean == 0.0
    with pytest.raises(HarmonicError, match="harmonics must be a whole number from 1 to below half"):
        Periodic.from_samples(x, 50.0, harmonics=16)


def test_periodic_mapping_and_sequence():
    assert Periodic(10.0, {2: 1j}).harmonics == (0j, 1j)
    assert Periodic(10.0, [1.0, 2.0]).harmonics == (1 + 0j, 2 + 0j)
    assert Sine(16.0, 200.0).coefficients()[1].tolist() == [200 + 0j]
    p = PulseTrain(500.0, 30.0, 4e-3, harmonics=8).to_periodic()
    np.testing.assert_array_equal(p.coefficients()[1], PulseTrain(500.0, 30.0, 4e-3, harmonics=8).coefficients()[1])


def test_third_octave_bands_touch_and_carry_the_rms():
    r = RandomBands.third_octave([16, 20, 25, 31.5], [1.0, 2.0, 3.0, 4.0])
    t = r.table
    assert np.all(t[1:, 0] == t[:-1, 1])
    np.testing.assert_allclose(np.sqrt(t[:, 2] * (t[:, 1] - t[:, 0])), [1, 2, 3, 4], rtol=1e-14)
    np.testing.assert_allclose(t[:, 0] * t[:, 1], [10 ** (n / 5) for n in (12, 13, 14, 15)], rtol=1e-14)
    with pytest.raises(HarmonicError, match="not a one-third-octave centre"):
        RandomBands.third_octave([17.8], [1.0])


def test_expand_an_array_parameter():
    items, name, values = expand(RandomBands([(10, 20, 1.0)], scale=[1.0, 4.0]))
    assert name == "scale" and [e.scale for e in items] == [1.0, 4.0]
    assert expand(Sine(16.0))[1] is None


@pytest.mark.parametrize("make,message", [
    (lambda: PulseTrain(500, 30, 1 / 30), "PulseTrain.width must be below 1 / rate"),
    (lambda: PulseTrain(500, 30, [1e-3, 0.04]), "PulseTrain.width must be below 1 / rate"),
    (lambda: PulseTrain(500, 0, 1e-3), "PulseTrain.rate must be > 0 and finite, got 0.0"),
    (lambda: PulseTrain(500, -3, 1e-3), "PulseTrain.rate must be > 0 and finite, got -3.0"),
    (lambda: PulseTrain(500, 30, 0), "PulseTrain.width must be > 0 and finite, got 0.0"),
    (lambda: PulseTrain(500, 30, 4e-3, harmonics=0), "PulseTrain.harmonics must be a whole number >= 1, got 0"),
    (lambda: PulseTrain(500, 30, 4e-3, harmonics=2.5), "PulseTrain.harmonics must be a whole number >= 1"),
    (lambda: PulseTrain(500, 30, 4e-3, harmonics=10**15), "needs .* of memory"),
    (lambda: PulseTrain(500, 30, 4e-3, shape="square"), "PulseTrain.shape must be one of"),
    (lambda: PulseTrain(float("nan"), 30, 4e-3), "PulseTrain.peak must be > 0 and finite, got nan"),
    (lambda: PulseTrain([1, 2], [20, 30], 4e-3), "only one parameter may be an array"),
    (lambda: Sine(16.0, quantity="velocity"), "quantity must be one of force, acceleration, got 'velocity'"),
    (lambda: RandomBands([(10, 20, -1.0)]), "band 1 PSD must be >= 0 and finite, got -1.0"),
    (lambda: RandomBands([(10, 20, float("nan"))]), "band 1 PSD must be >= 0 and finite, got nan"),
    (lambda: RandomBands([(30, 40, 1.0), (10, 20, 1.0)]), "must be sorted by frequency"),
    (lambda: RandomBands([(10, 30, 1.0), (20, 40, 1.0)]), "band 2 \\(20-40 Hz\\) overlaps band 1"),
    (lambda: RandomBands([(20, 10, 1.0)]), "band 1 needs f_lo < f_hi"),
    (lambda: RandomBands([]), "at least one band"),
    (lambda: RandomBands([(0, 10, 1.0)]), "band 1 f_lo must be > 0"),
    (lambda: Periodic(10.0, {0: 1.0}), "keys must be whole numbers >= 1"),
    (lambda: Periodic(10.0, [1.0], mean=5.0, quantity="acceleration"), "Periodic.mean must be 0"),
    (lambda: Periodic(10.0, [float("inf")]), "Periodic.harmonics\\[1\\] must be finite"),
])
def test_bad_input_is_one_line(make, message):
    with pytest.raises(HarmonicError, match=message) as e:
        make()
    assert "\n" not in str(e.value) and "np.float64" not in str(e.value)
