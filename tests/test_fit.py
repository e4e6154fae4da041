"""harmonic.fit: the analytic Jacobian, closed forms, recovery, standard errors, warnings and bad input."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic import Element, HarmonicError, Model, Point
from harmonic.fit import FitWarning, fit
from harmonic.fitkernel import Problem, Target, levenberg_marquardt, model_curve
from harmonic.quantities import THIRD_OCTAVES
from harmonic.sensitivity import _derivative_solve
from harmonic.sweep import model_arrays
from harmonic.engine.steady import dynamic_stiffness

from strategies import networks

F = np.array(THIRD_OCTAVES)


def curve(model, quantity="impedance", f=F, point=None, name=None):
    return xr.DataArray(model_curve(model, quantity, f, point=point), coords={"frequency": f}, dims="frequency",
                        name=name)


def one_mass(m=2.0, k=8000.0, c=30.0, tool_mass=0.0):
    return Model(name="one", id="one", drive="z1", points=(Point("z1", "hand", m),),
                 elements=(Element(("ground", "z1"), k, c),), tool_mass=tool_mass)


def ones(n):
    return np.ones(n)


# ------------------------------------------------------------------ Jacobian


def _targets(model, f):
    out = [Target("impedance", None, f, np.ones(f.size, complex), ones(f.size), ones(f.size)),
           Target("apparent_mass", None, f, np.ones(f.size, complex), ones(f.size), 2.0 * ones(f.size))]
    out += [Target("transmissibility", j, f, np.ones(f.size, complex), ones(f.size), ones(f.size))
            for j in range(model.n) if j != model.drive_index
            and np.abs(model_curve(model, "transmissibility", f, point=j)).min() > 1e-9]   # not cut off from d
    return out


@settings(max_examples=25)
@given(networks(max_points=4), st.lists(st.floats(1.0, 800.0), min_size=2, max_size=4, unique=True))
def test_jacobian_is_the_derivative_of_the_residual(model, freqs):
    """Fourth-order central differences in theta = ln p agree with the analytic Jacobian within their own error.

    The error of the h/2 differences is estimated by their distance to the h ones (a
    sharp resonance near a frequency makes the truncation error large, not the
    analytic derivative wrong); rounding adds ~1e-13 / h of the scale.
    """
    free = [k for k, v in model.parameters().items() if v > 0]
    P = Problem(model, free, _targets(model, np.array(sorted(freqs))))
    th = P.theta0
    r, J = P.residual_jacobian(th[None])

    def fd(h):
        E = np.eye(th.size) * h
        R = lambda k: P.residual(th[None] + k * E)                                # noqa: E731
        return ((R(-2) - R(2)) + 8 * (R(1) - R(-1))).T / (12 * h)                 # (N, P)

    coarse, fine = fd(2e-3), fd(1e-3)
    scale = max(1.0, np.abs(J).max())
    assert (np.abs(J[0] - fine) <= 2.0 * np.abs(fine - coarse) + 1e-8 * scale).all()


@settings(max_examples=20)
@given(networks(max_points=5), st.floats(1.0, 800.0))
def test_jacobian_uses_the_sensitivity_derivative(model, f0):
    """dH_d/dp through the symmetric adjoint equals the sensitivity module's -D^-1 (dD/dp) H, for every parameter."""
    names = list(model.parameters())
    P = Problem(model, names, [Target("impedance", None, np.array([f0]), np.ones(1, complex), ones(1), ones(1))])
    _, J = P.residual_jacobian(np.log(np.maximum(P.values, 1e-300))[None])
    m, C, K = model_arrays(model)
    w = np.array([2 * np.pi * f0])
    D = dynamic_stiffness(m, C, K, w)
    H = np.linalg.solve(D, np.eye(model.n)[model.drive_index].astype(complex)[None, :, None])[..., 0]
    dH = _derivative_solve(D, H, model, w, model.n)[0, model.drive_index]          # (Np,)
    dlog = -dH / H[0, model.drive_index] * P.values                                 # d ln Z_m / d ln p
    assert np.allclose(J[0, 0], dlog.real, rtol=1e-9, atol=1e-12)
    assert np.allclose(J[0, 1], dlog.imag, rtol=1e-9, atol=1e-12)


def test_one_mass_jacobian_closed_form():
    """Z_m = c + i (w m - k / w): d ln Z/d ln m = i w m / Z, d ln Z/d ln k = -i k / (w Z), d ln Z/d ln c = c / Z."""
    model = one_mass()
    f = np.array([5.0, 13.0, 90.0])
    w = 2 * np.pi * f
    P = Problem(model, ["z1.mass", "ground-z1.k", "ground-z1.c"], [Target("impedance", None, f, np.ones(3, complex),
                                                                         ones(3), ones(3))])
    r, J = P.residual_jacobian(P.theta0[None])
    Z = 30.0 + 1j * (w * 2.0 - 8000.0 / w)
    exact = np.stack([1j * w * 2.0 / Z, -1j * 8000.0 / (w * Z), 30.0 / Z], axis=-1)
    assert np.allclose(J[0, :3], exact.real, rtol=1e-13, atol=1e-15)
    assert np.allclose(J[0, 3:], exact.imag, rtol=1e-13, atol=1e-15)
    assert np.allclose(r[0, :3], np.log(np.abs(Z)), rtol=1e-14)
    assert np.allclose(r[0, 3:], np.angle(Z), rtol=1e-14)


def test_levenberg_marquardt_batched_equals_one_by_one():
    """A batch of starts gives each start's own answer (the starts do not interact)."""
    model = harmonic.load("iso10068-z", tool_mass=0.0)
    free = ["ground-z1.k", "z1-z2.c", "z2-z3.k"]
    P = Problem(model, free, [Target("impedance", None, F, model_curve(model, "impedance", F), ones(F.size),
                                     ones(F.size))])
    starts = P.theta0 + np.log(np.array([[1.3, 0.8, 1.2], [0.7, 1.4, 0.9]]))
    lo, hi = P.theta0 - 2.3, P.theta0 + 2.3
    both = levenberg_marquardt(P.residual_jacobian, starts, lo, hi, residual=P.residual)[0]
    for i in range(2):
        alone = levenberg_marquardt(P.residual_jacobian, starts[i:i + 1], lo, hi, residual=P.residual)[0]
        assert np.allclose(alone, both[i:i + 1], rtol=0, atol=1e-12)


# ------------------------------------------------------------------ fits


def test_one_mass_recovers_exactly_from_far():
    truth = one_mass()
    start = one_mass(m=1.1, k=15000.0, c=60.0)
    res = fit(start, curve(truth), free=["z1.mass", "ground-z1.k", "ground-z1.c"])
    assert res.success
    for name, v in truth.parameters().items():
        if name != "tool_mass":
            assert res.parameters[name] == pytest.approx(v, rel=1e-10)
    assert res.cost < 1e-25
    assert res.model.parameters()["ground-z1.k"] == res.parameters["ground-z1.k"]


@pytest.mark.parametrize("name", ["iso10068-z", "iso10068-y"])
def test_catalog_recovery_from_40_percent_off(name):
    """The catalog's own noise-free impedance, every body parameter free, starts 40 % off: <= 1e-6."""
    truth = harmonic.load(name, tool_mass=0.0)
    free = [k for k in truth.parameters() if k != "tool_mass"]
    signs = np.random.default_rng(7).choice([0.6, 1.4], size=len(free))
    start = truth.with_parameters(**{k: truth.parameters()[k] * s for k, s in zip(free, signs)})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FitWarning)      # correlated pairs are reported, rightly
        res = fit(start, curve(truth, name="impedance"), free=free)
    assert res.success
    worst = max(abs(res.parameters[k] / truth.parameters()[k] - 1) for k in free)
    assert worst <= 1e-6


def test_dong_joint_impedance_and_transmissibility_recovery():
    """Dong's structure needs more than the impedance: with the transmissibilities of z1-z3 jointly, all 14 return."""
    truth = harmonic.load("dong2007-v2", tool_mass=0.0)
    free = [k for k in truth.parameters() if k != "tool_mass"]
    data = {"impedance": curve(truth)}
    quantity = {"impedance": "impedance"}
    for j, pid in enumerate(truth.point_ids[:-1]):
        data[f"tr_{pid}"] = curve(truth, "transmissibility", point=j)
        quantity[f"tr_{pid}"] = f"transmissibility:{pid}"
    signs = np.random.default_rng(3).choice([0.6, 1.4], size=len(free))
    start = truth.with_parameters(**{k: truth.parameters()[k] * s for k, s in zip(free, signs)})
    res = fit(start, xr.Dataset(data), free=free, quantity=quantity, weights={"impedance": (2.0, 1.0)})
    assert max(abs(res.parameters[k] / truth.parameters()[k] - 1) for k in free) <= 1e-6
    assert set(res.quality()) == set(data)


def test_standard_errors_cover_the_truth_about_68_percent():
    """3 % log-normal noise on modulus and phase (radians): the truth within 1 stderr in about 68 % of replicas.

    A small Monte Carlo (40 replicas x 3 parameters; the report runs 200): the
    binomial spread of the fraction is ~4 %, so [0.5, 0.85] is a wide, safe band.
    """
    truth = harmonic.load("iso10068-z", tool_mass=0.0)
    free = ["ground-z1.k", "z1-z2.c", "z2-z3.k"]
    z = model_curve(truth, "impedance", F)
    rng = np.random.default_rng(11)
    inside = []
    for _ in range(40):
        noisy = z * np.exp(0.03 * rng.standard_normal(F.size) + 0.03j * rng.standard_normal(F.size))
        res = fit(truth, xr.DataArray(noisy, coords={"frequency": F}, dims="frequency"), free=free, starts=1)
        inside += [abs(res.parameters[k] - truth.parameters()[k]) <= res.stderr[k] for k in free]
    assert 0.5 <= np.mean(inside) <= 0.85


def test_global_search_finds_the_optimum_from_far():
    truth = harmonic.load("iso10068-z", tool_mass=0.0)
    free = ["z1.mass", "ground-z1.k", "z2-z3.k", "z2-z3.c"]
    start = truth.with_parameters(**{k: truth.parameters()[k] * 4.0 for k in free})
    res = fit(start, curve(truth), free=free, starts="global",
              bounds={k: (truth.parameters()[k] / 20, truth.parameters()[k] * 20) for k in free})
    assert max(abs(res.parameters[k] / truth.parameters()[k] - 1) for k in free) <= 1e-6


def test_apparent_mass_fit_and_residual_dataset():
    truth = one_mass()
    start = one_mass(m=2.6)
    res = fit(start, curve(truth, "apparent_mass", name="am"), free=["z1.mass"], quantity="apparent_mass")
    assert res.parameters["z1.mass"] == pytest.approx(2.0, rel=1e-10)
    ds = res.residual
    for var in ds.data_vars:
        assert ds[var].attrs["units"] and ds[var].attrs["long_name"]
    assert float(abs(ds.am_modulus_error).max()) < 1e-9
    assert res.quality()["am"][0] < 1e-9


def test_bound_and_identifiability_warnings():
    """k of a one-mass model fitted from its impedance only above resonance, pinned on its bound; a mass that
    does not enter the data (a glove's, from the transmissibility) has an infinite standard error."""
    truth = one_mass(k=8000.0)
    with pytest.warns(FitWarning, match="on its upper bound"):
        res = fit(one_mass(k=8000.0), curve(one_mass(k=50000.0)), free=["ground-z1.k"],
                  bounds={"ground-z1.k": (1e3, 2e4)})
    assert res.parameters["ground-z1.k"] == pytest.approx(2e4)
    gloved = harmonic.with_glove(truth, k=3e4, c=40.0, mass=0.1)
    palm = f"transmissibility:{truth.drive}"
    with pytest.warns(FitWarning, match="handle.mass is not identifiable"):
        res = fit(gloved, curve(gloved, "transmissibility", point=0), free=["glove.k", "glove.c", "handle.mass"],
                  quantity=palm)
    assert math.isinf(res.stderr["handle.mass"])
    assert res.stderr["glove.k"] < 1e-6 * res.parameters["glove.k"]


def test_glove_fit_recovers_k_and_c_from_transmissibility():
    hand = harmonic.load("iso10068-z", tool_mass=0.0)
    truth = harmonic.with_glove(hand, k=1.5e5, c=60.0, mass=0.02)
    start = harmonic.with_glove(hand, k=4e5, c=25.0, mass=0.02)
    f = np.array(harmonic.glovetr.THIRD_OCTAVE_CENTRES)
    res = fit(start, curve(truth, "transmissibility", f=f, point=2), free=["glove.k", "glove.c"],
              quantity="transmissibility:z3")
    assert res.parameters["glove.k"] == pytest.approx(1.5e5, rel=1e-9)
    assert res.parameters["glove.c"] == pytest.approx(60.0, rel=1e-9)


# ------------------------------------------------------------------ data


def _csv(tmp_path, text, name="z.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("header, convert", [
    ("frequency,modulus,phase", lambda z: (abs(z), np.degrees(np.angle(z)))),
    ("frequency [Hz],modulus [N s/m],phase [rad]", lambda z: (abs(z), np.angle(z))),
    ("frequency,real (N s/m),imag (N s/m)", lambda z: (z.real, z.imag)),
])
def test_csv_formats_fit_alike(tmp_path, header, convert):
    truth = one_mass()
    z = model_curve(truth, "impedance", F)
    a, b = convert(z)
    text = "# measured\n" + header + "\n" + "".join(f"{float(f)!r},{float(x)!r},{float(y)!r}\n" for f, x, y in zip(F, a, b))
    res = fit(one_mass(k=12000.0), str(_csv(tmp_path, text)), free=["ground-z1.k"])
    assert res.parameters["ground-z1.k"] == pytest.approx(8000.0, rel=1e-10)


BAD = [
    ("frequency,modulus,phase\n0,1,2\n10,1,2\n", "frequency must be finite and > 0 Hz, got 0.0"),
    ("frequency,modulus,phase\n-3,1,2\n10,1,2\n", "frequency must be finite and > 0 Hz, got -3.0"),
    ("frequency,modulus,phase\n10,1,2\n10,1,3\n", "frequency 10.0 Hz is given twice"),
    ("frequency,modulus,phase\n10,nan,2\n20,1,3\n", "modulus in data row 1 is nan"),
    ("frequency,modulus,phase [rad]\n10,1,20\n20,1,3\n", "phase in data row 1 is 20.0, more than 2 pi"),
    ("frequency,modulus,phase\n10,-1,20\n20,1,3\n", "modulus in data row 1 must be > 0"),
    ("frequency,modulus [kg],phase\n10,1,20\n", "modulus of the impedance must be in 'N s/m', got 'kg'"),
    ("frequency [kHz],modulus,phase\n10,1,20\n", "frequency must be in Hz, got 'kHz'"),
    ("f,modulus,phase\n10,1,20\n", "the columns must be frequency,modulus,phase or frequency,real,imag"),
    ("frequency,modulus,phase\n10,1\n", "row 2 has 2 fields"),
    ("frequency,modulus,phase\n10,1,x\n", "row 2 is not three numbers"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m for _, m in BAD])
def test_bad_csv_is_one_line(tmp_path, text, message):
    with pytest.raises(HarmonicError) as err:
        fit(one_mass(), str(_csv(tmp_path, text)), free=["ground-z1.k"])
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("kwargs, message", [
    (dict(free=["z9.mass"]), "free: unknown parameter 'z9.mass'"),
    (dict(free=[]), "free: no parameter to fit"),
    (dict(free=""), "free: no parameter to fit"),
    (dict(free=["z1.mass", "z1.mass"]), "free: parameter 'z1.mass' is given twice"),
    (dict(free=["tool_mass"]), "free: 'tool_mass' is 0 in the model"),
    (dict(free=["z1.mass"], bounds={"z1.mass": (2.0, 1.0)}), "bounds['z1.mass'] must satisfy 0 < lower < upper"),
    (dict(free=["z1.mass"], bounds={"ground-z1.k": (1.0, 2.0)}), "bounds: 'ground-z1.k' is not a free parameter"),
    (dict(free=["z1.mass"], starts=0), "starts must be >= 1"),
    (dict(free=["z1.mass"], starts="best"), "starts must be a number of starts, 'global'"),
    (dict(free=["z1.mass"], weights=-1.0), "weights for 'data' must be >= 0"),
    (dict(free=["z1.mass"], quantity="transmissibility"), "name the point"),
    (dict(free=["z1.mass"], quantity="transmissibility:z7"), "transmissibility to point 'z7'"),
])
def test_bad_options_are_one_line(kwargs, message):
    with pytest.raises(HarmonicError) as err:
        fit(one_mass(), curve(one_mass()), **kwargs)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_bad_dataarrays():
    z = curve(one_mass())
    with pytest.raises(HarmonicError, match="must be complex"):
        fit(one_mass(), abs(z), free=["z1.mass"])
    with pytest.raises(HarmonicError, match="NaN or infinite"):
        fit(one_mass(), z.where(z.frequency != 16.0), free=["z1.mass"])
    with pytest.raises(HarmonicError, match="'frequency' coordinate"):
        fit(one_mass(), z.rename(frequency="f"), free=["z1.mass"])
