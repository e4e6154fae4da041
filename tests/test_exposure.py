"""Digital Wh against the analogue one; exposure figures against closed forms; spectra and Welch coverage."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic.digital import weight, wh_digital_error, wh_sos
from harmonic.errors import HarmonicError
from harmonic.exposure import exposure, parse_duration, years_to_blanching
from harmonic.recording import Recording
from harmonic.spectrum import spectrum
from harmonic.weighting import wh

RATES = (2825.0, 3000.0, 5000.0, 8192.0, 10_000.0, 12_800.0, 25_600.0, 48_000.0, 96_000.0)


@pytest.mark.parametrize("rate", RATES)
def test_digital_wh_within_0p1_db_up_to_rate_over_8(rate):
    assert wh_digital_error(rate) <= 0.1
    if rate <= 25_600:
        assert wh_digital_error(rate) <= 0.005          # measured 0.004 dB at worst here


def test_digital_filter_in_time_matches_analogue_gain():
    """A sine through sosfilt (after its transient) has amplitude |Wh(f)| within 0.1 dB."""
    from scipy.signal import sosfilt

    rate = 10_000.0
    t = np.arange(40_000) / rate
    for f in (6.3, 16.0, 100.0, 1000.0, 1250.0):
        y = sosfilt(np.array(wh_sos(rate)), np.sin(2 * np.pi * f * t))[20_000:]
        amp = np.sqrt(2 * np.mean(y**2))
        assert abs(20 * np.log10(amp / abs(complex(wh(f))))) < 0.1


def _sines(rate=10_000.0, seconds=4.0, lines=((16.0, 3.0), (80.0, 1.0), (500.0, 2.0)), axes=3, seed=0):
    n = int(rate * seconds)
    t = np.arange(n) / rate
    rng = np.random.default_rng(seed)
    out = []
    for j in range(axes):
        x = sum(a * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) * (j + 1) for f, a in lines)
        out.append(x)
    exact = [math.sqrt(sum((a * (j + 1) * abs(complex(wh(f)))) ** 2 / 2 for f, a in lines)) for j in range(axes)]
    return Recording(np.array(out), rate), np.array(exact)


def test_sum_of_sines_on_bins_fft_is_exact_and_filter_within_0p1_db():
    r, exact = _sines()
    fft = exposure(r, durations=1.0, method="fft", spectra=False)
    np.testing.assert_allclose(fft.a_hw.values[0], exact, rtol=1e-12)
    filt = exposure(r, durations=1.0, spectra=False)
    err_db = 20 * np.log10(filt.a_hw.values[0] / exact)
    assert np.all(np.abs(err_db) < 0.1)
    y = weight(r, method="fft").samples
    np.testing.assert_allclose(np.sqrt(np.mean(y**2, axis=1)), exact, rtol=1e-12)


def test_exposure_closed_forms_for_two_tasks():
    r1, e1 = _sines()
    r2, e2 = _sines(lines=((31.5, 10.0),), seed=4)
    ds = exposure([r1, r2], durations=["2h", "30min"], method="fft", spectra=False)
    ahv = np.array([np.sqrt(np.sum(e1**2)), np.sqrt(np.sum(e2**2))])
    T = np.array([2.0, 0.5])
    np.testing.assert_allclose(ds.a_hv.values, ahv, rtol=1e-12)
    np.testing.assert_allclose(ds.partial_A8.values, ahv * np.sqrt(T / 8), rtol=1e-12)
    A8 = np.sqrt(np.sum(ahv**2 * T) / 8)
    assert float(ds.A8) == pytest.approx(A8, rel=1e-12)
    np.testing.assert_allclose(ds.points.values, 2 * ahv**2 * T, rtol=1e-12)
    assert float(ds.points_total) == pytest.approx(100 * (A8 / 2.5) ** 2, rel=1e-12)
    np.testing.assert_allclose(ds.time_to_action.values, 8 * (2.5 / ahv) ** 2, rtol=1e-12)
    np.testing.assert_allclose(ds.time_to_limit.values, 8 * (5.0 / ahv) ** 2, rtol=1e-12)
    assert float(ds.years_to_blanching) == pytest.approx(31.8 * A8 ** -1.06, rel=1e-12)
    assert ds.attrs["verdict"] in (
        "below the action value", "at or above the action value", "at or above the limit value")
    for v in ds.data_vars:
        assert ds[v].attrs.get("units") and ds[v].attrs.get("long_name"), v


def test_impulsiveness_of_a_sine_and_running_blocks():
    rate = 5000.0
    t = np.arange(int(4 * rate)) / rate
    a = np.where(t < 2.0, 2.0, 4.0) * np.sin(2 * np.pi * 50 * t)
    ds = exposure(Recording(a + 0.3, rate), durations=8.0, method="fft", spectra=False)
    u = ds.sel(axis="x", weighting="unweighted").isel(task=0)
    rms = math.sqrt((4 + 16) / 2 / 2)
    assert float(u.peak) == pytest.approx(4.0, rel=1e-9)                   # the mean (offset) removed
    assert float(u.crest_factor) == pytest.approx(4.0 / rms, rel=1e-9)
    m4 = (2**4 + 4**4) / 2 * 3 / 8
    assert float(u.kurtosis) == pytest.approx(m4 / rms**4, rel=1e-9)
    assert float(u.rmq) == pytest.approx(m4 ** 0.25, rel=1e-9)
    assert float(u.rmq8) == pytest.approx(m4 ** 0.25, rel=1e-9)              # T = 8 h
    run = ds.running_a_hw.sel(axis="x").values[0]
    w = abs(complex(wh(50.0)))
    assert run.size == 4
    # the amplitude steps at 0 and 2 s spread a little under the weighting (it is not local in time): 1 %
    np.testing.assert_allclose(run[[0, 3]], [2 * w / math.sqrt(2), 4 * w / math.sqrt(2)], rtol=1e-2)


@settings(max_examples=10, deadline=None)
@given(st.permutations([0, 1, 2]), st.floats(0.1, 8.0))
def test_a_hv_and_A8_invariant_to_permuting_axes(perm, hours):
    r, _ = _sines(rate=4000.0, seconds=1.0)
    p = Recording(r.samples[list(perm)], r.rate, axes=tuple(r.axes[i] for i in perm))
    a = exposure(r, durations=hours, method="fft", spectra=False)
    b = exposure(p, durations=hours, method="fft", spectra=False)
    assert b.a_hv.item() == pytest.approx(a.a_hv.item(), rel=1e-13)
    assert float(b.A8) == pytest.approx(float(a.A8), rel=1e-13)
    np.testing.assert_array_equal(b.a_hw.sel(axis=list(a.axis.values)).values, a.a_hw.values)


def test_spectrum_exact_lines_and_weighted_band():
    r, _ = _sines(lines=((16.0, 3.0), (500.0, 2.0)), axes=1)
    ds = spectrum(r, method="fft")
    u = ds.band_rms.sel(weighting="unweighted").values[0]
    w = ds.band_rms.sel(weighting="Wh").values[0]
    bands = list(ds.band.values)
    assert u[bands.index(16.0)] == pytest.approx(3 / math.sqrt(2), rel=1e-12)
    assert w[bands.index(500.0)] == pytest.approx(2 / math.sqrt(2) * abs(complex(wh(500.0))), rel=1e-12)
    assert np.sum(u**2) == pytest.approx((9 + 4) / 2, rel=1e-12)


def test_welch_intervals_cover_the_true_band_rms():
    """White Gaussian noise of variance s^2 has PSD 2 s^2 / rate: the 95 % intervals cover it in about 95 % of bands."""
    rate, s = 8192.0, 2.0
    rng = np.random.default_rng(7)
    r = Recording(s * rng.standard_normal((3, int(rate * 30))), rate)
    ds = spectrum(r)
    true = np.sqrt(2 * s**2 / rate * (ds.band_upper - ds.band_lower)).values
    lo = ds.band_rms_low.sel(weighting="unweighted").values
    hi = ds.band_rms_high.sel(weighting="unweighted").values
    inside = (lo <= true) & (true <= hi)
    assert inside.mean() >= 0.85


def test_bad_exposure_input():
    r, _ = _sines(rate=4000.0, seconds=1.0)
    with pytest.raises(HarmonicError, match=r"durations: give one per recording \(2\), got 1"):
        exposure([r, r], durations=["1h"])
    with pytest.raises(HarmonicError, match="duration must be from 0 to 24 h a day, got '25h'"):
        exposure(r, durations="25h")
    with pytest.raises(HarmonicError, match="too low for the 1250 Hz band"):
        exposure(Recording(np.zeros(3000), 2000.0), durations=1.0)
    with pytest.raises(HarmonicError, match="recordings must be a Recording"):
        exposure("file.csv", durations=1.0)
    assert parse_duration("1 h 30 min") == 1.5
    assert float(years_to_blanching(0.0)) == math.inf


def test_compiled_pass_equals_scipy_sosfilt_and_numpy_sums(monkeypatch):
    from harmonic.engine.whpass import compiled

    r, _ = _sines(rate=5000.0, seconds=2.0)
    noisy = Recording(r.samples + np.random.default_rng(2).standard_normal(r.shape), r.rate)
    a = exposure(noisy, durations=1.0, spectra=False)
    monkeypatch.setenv("HARMONIC_ENGINE", "numpy")
    assert not compiled()
    b = exposure(noisy, durations=1.0, spectra=False)
    for v in ("a_hw", "a_rms", "peak", "kurtosis", "rmq", "running_a_hw"):
        np.testing.assert_allclose(a[v].values, b[v].values, rtol=1e-11, atol=0)


def test_running_blocks_across_pieces_equal_one_reshape():
    from harmonic.exposure import _Blocks

    y = np.random.default_rng(5).standard_normal((2, 1003))
    b = _Blocks(10)
    for lo, hi in ((0, 7), (7, 8), (8, 333), (333, 1003)):
        b.feed(y[:, lo:hi])
    ref = np.sqrt(np.mean(y[:, :1000].reshape(2, 100, 10) ** 2, axis=2))
    np.testing.assert_allclose(b.result(2), ref, rtol=1e-13)
