"""ISO 5349-1 Wh weighting (ISO 8041 filter definition) and A(8)."""

import numpy as np
import pytest
from scipy import signal

from harmonic.errors import HarmonicError
from harmonic.weighting import F1, F2, F4, daily_exposure, wh, wh_magnitude


def _reference(f):
    """Wh from the polynomial coefficients of the three filters (scipy.signal.freqs), independently of wh()."""
    w1, w2, w3, w4 = 2 * np.pi * 10**0.8, 2 * np.pi * 10**3.1, 100.0, 100.0
    q1 = q2 = 1 / np.sqrt(2)
    num = np.polymul(np.polymul([1, 0, 0], [w2**2]), np.array([1, w3]) * w4**2 / w3)
    den = np.polymul(np.polymul([1, w1 / q1, w1**2], [1, w2 / q2, w2**2]), [1, w4 / 0.64, w4**2])
    _, h = signal.freqs(num, den, worN=2 * np.pi * f)
    return h


def test_wh_matches_its_defining_formula_at_many_frequencies():
    f = np.geomspace(0.1, 1e5, 400)
    np.testing.assert_allclose(wh(f), _reference(f), rtol=1e-12, atol=0)


def test_wh_limits():
    assert wh(0.0) == 0
    low = np.array([1e-3, 1e-2])
    np.testing.assert_allclose(wh_magnitude(low), (low / F1) ** 2, rtol=1e-2)        # rises as (f/f1)^2
    mid = np.array([200.0, 300.0])
    np.testing.assert_allclose(wh_magnitude(mid), F4 / mid, rtol=2e-2)               # velocity: f4/f
    high = np.array([1e5, 1e6])
    np.testing.assert_allclose(wh_magnitude(high), F2**2 * F4 / high**3, rtol=3e-2)  # falls as f^-3
    assert np.all(wh_magnitude(np.geomspace(1, 1e4, 200)) <= 1.0 + 0.0)
    # the two band-limiting corners: each Butterworth is 1/sqrt(2) there (times the rest of the filter)
    assert abs(float(wh_magnitude(10.0)) - 0.9514) < 1e-4


def test_wh_iso_5349_table_values():
    """ISO 5349-1 Table A.2 weighting factors at the exact one-third-octave centres (3 digits)."""
    table = {8: 0.727, 9: 0.873, 10: 0.951, 11: 0.958, 12: 0.896, 13: 0.782, 14: 0.647, 15: 0.519,
             16: 0.411, 17: 0.324, 18: 0.256, 19: 0.202, 20: 0.160, 21: 0.127}
    for n, value in table.items():
        assert abs(float(wh_magnitude(10 ** (n / 10))) - value) <= 0.0015, n


def test_wh_bad_input():
    with pytest.raises(HarmonicError, match="frequency must be finite and >= 0 Hz, got -1.0"):
        wh([10.0, -1.0])
    with pytest.raises(HarmonicError, match="nan"):
        wh(np.nan)


def test_daily_exposure():
    assert daily_exposure(4.0, 8.0) == 4.0
    np.testing.assert_allclose(daily_exposure(np.array([2.0, 3.0]), 0.5), [0.5, 0.75])
    with pytest.raises(HarmonicError, match="hours must be finite and >= 0, got -1.0"):
        daily_exposure(1.0, -1.0)
