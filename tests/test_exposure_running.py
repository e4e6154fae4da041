"""The running a_hw with exponential averaging (ISO 8041, time constant 1 s): closed forms and the ripple bound."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic.errors import HarmonicError
from harmonic.exposure import TAU, _Exponential
from harmonic.recording import Recording
from harmonic.weighting import wh


def _ripple(f: float, rate: float, tau: float) -> float:
    """|H| at 2 f of the averaging filter (1 - d) / (1 - d z^-1), d = e^{-T/tau}: a sine's mean-square ripple."""
    d = math.exp(-1.0 / (rate * tau))
    return (1 - d) / abs(1 - d * np.exp(-2j * np.pi * 2 * f / rate))


def test_a_step_rises_as_one_minus_exp():
    """a^2 = A^2 from rest: ms = A^2 (1 - e^{-t/tau}) at the end of each block, whatever the pieces."""
    rate, A, size = 1000.0, 3.0, 250
    run = _Exponential(size, rate, TAU)
    x = np.full((2, 5000), A)
    for lo, hi in ((0, 1), (1, 249), (249, 251), (251, 3333), (3333, 5000)):
        run.feed(x[:, lo:hi])
    t = np.arange(1, 21) * size / rate
    np.testing.assert_allclose(run.result(2) ** 2, np.broadcast_to(A * A * (1 - np.exp(-t / TAU)), (2, 20)),
                               rtol=1e-12)


@settings(max_examples=25, deadline=None)
@given(f=st.floats(10.0, 500.0), A=st.floats(0.01, 100.0))
def test_a_settled_sine_reads_its_rms_to_the_ripple(f, A):
    """A sin(2 pi f t): after settling, the running value is A / sqrt(2) within the mean square's ripple."""
    rate = 4000.0
    run = _Exponential(400, rate, TAU)
    t = np.arange(int(14 * rate)) / rate
    run.feed(A * np.sin(2 * np.pi * f * t)[None, :])
    late = run.result(1)[0][-30:]                         # t >= 11 s: the start's transient is below 2 e^-11
    bound = _ripple(f, rate, TAU) + 2 * math.exp(-11.0)
    assert np.all(np.abs(late**2 / (A * A / 2) - 1) <= bound * (1 + 1e-6))


def test_exposure_of_a_sine_stores_the_exponential_running_value():
    rate, f, A = 5000.0, 80.0, 4.0
    t = np.arange(int(12 * rate)) / rate
    ds = harmonic.exposure(Recording(A * np.sin(2 * np.pi * f * t), rate), durations=1.0, method="fft",
                           spectra=False, running="exponential")
    run = ds.running_a_hw.sel(axis="x").isel(task=0).values
    target = A * abs(complex(wh(f))) / math.sqrt(2)       # the weighted sine's RMS (exact FFT weighting)
    assert run.size == 12 and ds.attrs["running"] == "exponential"
    assert "exponential" in ds.running_a_hw.attrs["long_name"] and ds.running_a_hw.attrs["time_constant"] == TAU
    assert run[0] == pytest.approx(target * math.sqrt(1 - math.exp(-1.0)), rel=2 * _ripple(f, rate, TAU))
    assert np.all(np.abs(run[10:] ** 2 / target**2 - 1) <= _ripple(f, rate, TAU) + 2 * math.exp(-11.0))
    linear = harmonic.exposure(Recording(A * np.sin(2 * np.pi * f * t), rate), durations=1.0, method="fft",
                               spectra=False)
    assert linear.attrs["running"] == "linear" and "blocks" in linear.running_a_hw.attrs["long_name"]


def test_a_bad_running_is_one_line():
    with pytest.raises(HarmonicError, match=r"^running must be 'linear' or 'exponential', got 'slow'$"):
        harmonic.exposure(Recording(np.zeros(10_000), 5000.0), durations=1.0, running="slow")
