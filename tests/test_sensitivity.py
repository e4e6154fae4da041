"""Analytic sensitivities d ln P / d ln p against central finite differences of harmonic.sweep."""

import numpy as np
import pytest

import harmonic
from harmonic import HarmonicError
from harmonic.sensitivity import sensitivity

F = np.array([2.0, 16.0, 30.0, 60.0, 90.0, 250.0, 1000.0])
H = 1e-5      # step in ln p: truncation ~ H^2, rounding ~ 1e-16 / H


def _fd(model, name, value, f):
    """Central difference of ln P over ln p, every kind per point and the total."""
    out = {}
    runs = []
    for sign in (1.0, -1.0):
        p = value * np.exp(sign * H)
        tm = p if name == "tool_mass" else model.tool_mass
        runs.append(harmonic.sweep(model.with_parameters(**{name: p}), f, tool_mass=tm).isel(variant=0))
    up, dn = runs
    for var in ("inertia", "loss", "elasticity", "total"):
        out[var] = (np.log(up[var].values) - np.log(dn[var].values)) / (2 * H)
    pt_up = sum(up[k] for k in harmonic.engine.products.KINDS).values
    pt_dn = sum(dn[k] for k in harmonic.engine.products.KINDS).values
    out["point_total"] = (np.log(pt_up) - np.log(pt_dn)) / (2 * H)
    return out


@pytest.mark.parametrize("variant", harmonic.PAPER)
def test_matches_central_finite_differences(variant):
    s = sensitivity(variant, F)
    model = harmonic.load(variant)
    worst = 0.0
    for name, value in model.parameters().items():
        fd = _fd(model, name, value, F)
        for var, ref in fd.items():
            an = s[var].sel(variant=variant, parameter=name).values
            if an.ndim == 2:
                an, ref = an[:, :model.n], ref[:, :model.n]
            np.testing.assert_allclose(an, ref, rtol=0, atol=1e-6, err_msg=f"{variant} {name} {var}")
            worst = max(worst, float(np.max(np.abs(an - ref))))
    assert worst < 1e-6


def test_scaling_identity_sums_to_minus_one():
    # D(l p) = l D(p) for all masses, k, c: Z -> Z / l and every power -> P / l.
    s = sensitivity("all", F)
    for var in ("inertia", "loss", "elasticity", "point_total", "total"):
        summed = s[var].sum("parameter", min_count=1)
        np.testing.assert_allclose(summed.values[np.isfinite(summed.values)], -1.0, atol=1e-9)


def test_union_of_parameters_nan_where_missing():
    s = sensitivity("all", [16.0])
    assert np.isnan(s.total.sel(variant="iso10068-z", parameter="z4.mass")).all()
    assert np.isfinite(s.total.sel(variant="dong2007-v1", parameter="z4.mass")).all()
    assert s.value.sel(variant="dong2007-v2", parameter="z2-z4.k") == 38680.0
    assert list(s.parameter.values[:4]) == ["z1.mass", "z2.mass", "z3.mass", "z4.mass"]
    assert s.parameter.values[-1] == "tool_mass"


def test_window_is_refused():
    with pytest.raises(HarmonicError, match="steady state only"):
        sensitivity("iso10068-z", [16.0], window=300.0)
