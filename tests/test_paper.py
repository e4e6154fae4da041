"""Tier 1: the paper's printed numbers (Dobry & Hermann 2015).

The values below are transcribed from the paper as test references; the code
never sees them.
"""

import numpy as np
import pytest

import harmonic

#: Table 4, resonant frequency of subsystem j [Hz], as printed.
TABLE4 = {
    "dong2007-v1": [8.37, 26.04, 223.7, 27.73],
    "dong2007-v2": [9.04, 36.44, 134.1, 19.94],
    "dong2007-v3": [8.79, 37.41, 178.2, 24.67],
    "dong2007-v4": [8.96, 34.38, 212.5, 28.70],
    "iso10068-z": [51.33, 107.96, 4.73],
}

#: Table 5, relative error |IG - 100 %| at 16, 30, 60, 90 Hz, as printed [%].
TABLE5 = {
    "dong2007-v2": [2, 47, 14, 2],
    "dong2007-v3": [22, 78, 31, 12],
    "dong2007-v1": [43, 101, 36, 16],
    "dong2007-v4": [40, 104, 45, 20],
}


def printed_digits(value: float) -> int:
    text = repr(value)
    return len(text.split(".")[1]) if "." in text else 0


@pytest.mark.parametrize("variant", list(TABLE4))
def test_table4_resonances_to_the_printed_digits(variant):
    got = harmonic.resonances(variant).sel(variant=variant).values
    for j, printed in enumerate(TABLE4[variant]):
        digits = printed_digits(printed)
        assert round(float(got[j]), digits) == pytest.approx(printed, abs=1e-9), (variant, j + 1)


@pytest.fixture(scope="module")
def paper_window():
    return harmonic.compare(harmonic.sweep("all", harmonic.PAPER_FREQUENCIES, window=300.0))


@pytest.mark.parametrize("variant", list(TABLE5))
def test_table5_from_the_300_s_window_within_one_point(paper_window, variant):
    got = paper_window.relative_error.sel(variant=variant).values
    np.testing.assert_allclose(got, TABLE5[variant], atol=1.0)


def test_table5_is_not_the_steady_state():
    """The steady state misses Table 5 by several points (the start-up transient is in the paper's numbers)."""
    steady = harmonic.compare(harmonic.sweep("all", harmonic.PAPER_FREQUENCIES))
    worst = max(np.abs(steady.relative_error.sel(variant=v).values - TABLE5[v]).max() for v in TABLE5)
    assert worst > 5.0


@pytest.mark.parametrize("window", [None, 300.0])
def test_iso_shares_at_16_hz(window):
    """Fig. 5a: ISO 10068 at 16 Hz, 40 % shoulder-arm, 34 % forearm-elbow, 26 % tool-hand."""
    ds = harmonic.sweep("iso10068-z", [16.0], window=window)
    shares = ds.share.sel(variant="iso10068-z", frequency=16.0).values
    np.testing.assert_allclose(shares, [40, 34, 26], atol=1.0)


def test_variant_ii_is_closest_to_iso_at_every_frequency(paper_window):
    """Section 4: variant II agrees best with ISO 10068 regardless of the frequency."""
    err = paper_window.relative_error.sel(variant=list(TABLE5))
    assert (err.idxmin("variant") == "dong2007-v2").all()


def test_dong_theoretical_point_is_first_at_every_frequency(paper_window):
    """Section 4: in Dong's model the theoretical point z3 + z4 takes 67-99 % of the power."""
    seg = paper_window.segment_share.sel(variant=list(TABLE5))
    assert (seg.idxmax("segment") == "hand-tool").all()
