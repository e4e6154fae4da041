"""compare(): the paper's metrics, on sweeps and on studies."""

import numpy as np
import pytest

import harmonic


def test_reference_is_swept_when_absent():
    both = harmonic.compare(harmonic.sweep("all", [16.0, 90.0]))
    alone = harmonic.compare(harmonic.sweep("dong2007-v2", [16.0, 90.0]))
    np.testing.assert_allclose(alone.ig.values, both.ig.sel(variant=["dong2007-v2"]).values, rtol=1e-13)


def test_definitions():
    """IP is the ratio of the kind sums, IG of the totals (eq. 4.1, 4.8); segment shares add up to 100 %."""
    ds = harmonic.sweep("all", [30.0])
    c = harmonic.compare(ds)
    v, r = ds.sel(variant="dong2007-v1"), ds.sel(variant="iso10068-z")
    for kind in ("inertia", "loss", "elasticity"):
        expected = 100 * v[kind].sum("point") / r[kind].sum("point")
        assert c.ip.sel(kind=kind, variant="dong2007-v1").item() == pytest.approx(expected.item(), rel=1e-13)
    assert c.ig.sel(variant="dong2007-v1").item() == pytest.approx(100 * v.total.item() / r.total.item(), rel=1e-13)
    np.testing.assert_allclose(c.segment_share.sum("segment"), 100.0, rtol=1e-12)
    assert c.relative_error.attrs["units"] == "%"


def test_study_dims_are_carried_through():
    ds = harmonic.study("all", [16.0, 30.0], vary={"tool_mass": [2.0, 6.0]})
    c = harmonic.compare(ds)
    assert c.relative_error.dims == ("variant", "tool_mass", "frequency")
    plain = harmonic.compare(harmonic.sweep("all", [16.0, 30.0], tool_mass=2.0))
    np.testing.assert_allclose(c.relative_error.sel(tool_mass=2.0).values, plain.relative_error.values, rtol=1e-12)
    np.testing.assert_allclose(c.segment_share.sel(tool_mass=2.0).values, plain.segment_share.values, rtol=1e-12)


def test_a_study_must_include_its_reference():
    ds = harmonic.study("dong2007-v2", [16.0], vary={"tool_mass": [2.0, 6.0]})
    with pytest.raises(harmonic.HarmonicError, match="reference 'iso10068-z' is not in this study"):
        harmonic.compare(ds)
