"""A recording drives the body: periodic reading = respond(Periodic); random reading; tri-axial; time domain."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic.errors import HarmonicError
from harmonic.excitation import Periodic, RandomBands
from harmonic.recorded import as_excitation
from harmonic.recording import Recording
from harmonic.weighting import wh

MODELS = {"x": "iso10068-x", "y": "iso10068-y", "z": "iso10068-z"}
VARS = ("inertia", "loss", "elasticity", "total", "input_power", "absorbed", "absorbed_segment", "a_rms", "a_hw")


def _record(n=512, rate=512.0, top=120, seed=0, axes=3):
    """Band-limited (lines 1..top) random periodic record, rms about 5 m/s^2 per axis, plus a 31 Hz sine."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    out = []
    for _ in range(axes):
        X = np.zeros(n // 2 + 1, complex)
        X[1:top + 1] = rng.standard_normal(top) + 1j * rng.standard_normal(top)
        x = np.fft.irfft(X, n=n)
        out.append(5 * x / x.std() + 3 * np.sin(2 * np.pi * 31 * t))
    return Recording(np.array(out), rate, name="synthetic")


def test_periodic_reading_equals_respond_of_the_same_periodic():
    r = _record(axes=1)
    x = r.samples[0]
    H = 150
    p = Periodic.from_samples(x, r.rate / x.size, harmonics=H, quantity="acceleration")
    a = harmonic.respond(["iso10068-z", "dong2007-v3"], r, as_="periodic", fmax=150.0)
    b = harmonic.respond(["iso10068-z", "dong2007-v3"], p)
    assert a.attrs["recording_reading"] == "periodic"
    for v in VARS:
        np.testing.assert_allclose(a[v].values, b[v].values, rtol=1e-9, atol=0, equal_nan=True)


def test_periodic_reading_a_hw_closed_form():
    r = _record(axes=1)
    a = harmonic.respond("iso10068-z", r, as_="periodic", fmax=256.0 - 1)
    X = np.fft.rfft(r.samples[0])
    k = np.arange(1, 256)
    exact = np.sqrt(np.sum((2 * np.abs(X[k]) / 512) ** 2 * np.abs(wh(k * 1.0)) ** 2) / 2)
    assert a.a_hw.item() == pytest.approx(exact, rel=1e-12)


def test_tri_axial_has_axis_dim_and_totals():
    r = _record()
    ds = harmonic.respond(MODELS, r, as_="periodic", fmax=150.0)
    assert list(ds.axis.values) == ["x", "y", "z"] and list(ds.axis_variant.values) == list(MODELS.values())
    singles = [harmonic.respond(m, Recording(r.samples[i], r.rate), as_="periodic", fmax=150.0)
               for i, m in enumerate(MODELS.values())]
    np.testing.assert_allclose(ds.input_power_total.item(), sum(s.input_power.item() for s in singles), rtol=1e-13)
    np.testing.assert_allclose(ds.a_hv.item(), np.sqrt(sum(s.a_hw.item() ** 2 for s in singles)), rtol=1e-13)
    seg = sum(s.absorbed_segment.values.ravel() for s in singles)
    np.testing.assert_allclose(ds.absorbed_segment_total.values.ravel(), seg, rtol=1e-13)
    for v in ("a_hv", "input_power_total", "absorbed_segment_total"):
        assert ds[v].attrs["units"] and ds[v].attrs["long_name"]
    harmonic.contract.check(ds)              # the shared names and attrs (tool mass, excitation) of every result


@settings(max_examples=8, deadline=None)
@given(st.permutations(["x", "y", "z"]))
def test_a_hv_and_total_power_invariant_to_permuting_axes_with_their_models(perm):
    r = _record(n=256, rate=256.0, top=60)
    ref = harmonic.respond(MODELS, r, as_="periodic", fmax=100.0)
    idx = [r.axes.index(a) for a in perm]
    q = Recording(r.samples[idx], r.rate, axes=tuple(perm))
    ds = harmonic.respond({a: MODELS[a] for a in perm}, q, as_="periodic", fmax=100.0)
    assert ds.a_hv.item() == pytest.approx(ref.a_hv.item(), rel=1e-13)
    assert ds.input_power_total.item() == pytest.approx(ref.input_power_total.item(), rel=1e-13)


def test_random_reading_is_the_welch_band_psd_with_an_interval():
    rate = 4096.0
    rng = np.random.default_rng(11)
    s = 3.0
    r = Recording(s * rng.standard_normal(int(rate * 20)), rate)
    exc, info = as_excitation(r, as_="random", fmax=400.0)
    assert isinstance(exc, RandomBands) and exc.quantity == "acceleration"
    t = exc.table
    true = RandomBands(tuple((lo, hi, 2 * s * s / rate) for lo, hi, _ in t), quantity="acceleration")
    a = harmonic.respond("iso10068-z", r, as_="random", fmax=400.0)
    b = harmonic.respond("iso10068-z", true)
    lo, hi = a.input_power_low.item(), a.input_power_high.item()
    assert lo < a.input_power.item() < hi
    assert lo <= b.input_power.item() <= hi


def test_time_domain_check_of_the_absorbed_power():
    """Absorbed power per element from the recording against DOP853 stepping driven by the recording itself."""
    from validation.prescribed import simulate_prescribed

    r = _record(n=256, rate=256.0, top=50, axes=1)
    ds = harmonic.respond("iso10068-z", r, as_="periodic", fmax=60.0)
    sim = simulate_prescribed("iso10068-z", r.samples[0], r.rate, fmax=60.0, rtol=1e-10)
    np.testing.assert_allclose(ds.absorbed.values.ravel()[:sim["absorbed"].size], sim["absorbed"], rtol=1e-7)
    assert ds.input_power.item() == pytest.approx(sim["input_power"], rel=1e-7)


def test_recording_errors():
    r = _record()
    with pytest.raises(HarmonicError, match="a 3-axis recording needs a model per axis"):
        harmonic.respond("iso10068-z", r)
    with pytest.raises(HarmonicError, match="axis 'w' is not in the recording"):
        harmonic.respond({"w": "iso10068-z"}, r)
    with pytest.raises(HarmonicError, match="as_ must be one of periodic, random"):
        harmonic.respond(MODELS, r, as_="steady")
    with pytest.raises(HarmonicError, match="as_ and fmax apply to a Recording excitation only"):
        harmonic.respond("iso10068-z", harmonic.Sine(16.0), as_="periodic")
    with pytest.raises(HarmonicError, match="window: not offered for a recording"):
        harmonic.respond(MODELS, r, window=1.0)
