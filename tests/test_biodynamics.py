"""Biodynamic responses (impedance, input and absorbed power): closed forms by hand, limits, random networks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic import Element, HarmonicError, Model, Point, io
from harmonic.errors import ModelError
from harmonic.modelfile import parse_model
from harmonic.quantities import element_segments, unit_response
from harmonic.responses import balance, responses
from harmonic.study import study
from harmonic.sweep import model_arrays

from strategies import frequencies, networks


def oscillator(m=2.0, k=5e4, c=40.0, tool=0.5):
    return Model(name="osc", id="osc", drive="z1", points=(Point("z1", "mass", m),),
                 elements=(Element(("ground", "z1"), k=k, c=c),), tool_mass=tool)


def two_mass(tool=0.0):
    return Model(name="two", id="two", drive="z2", tool_mass=tool,
                 points=(Point("z1", "arm", 3.0, "shoulder-arm"), Point("z2", "hand", 0.4, "hand-tool")),
                 elements=(Element(("ground", "z1"), k=2e4, c=60.0), Element(("z1", "z2"), k=8e3, c=25.0)))


F = np.array([3.0, 11.0, 25.9, 80.0, 400.0])


# ----------------------------------------------------------------------------- closed forms by hand
def test_one_mass_oscillator_by_hand():
    m, k, c, tool, F0 = 2.0, 5e4, 40.0, 0.5, 30.0
    ds = responses(oscillator(m, k, c, tool), F, force=F0, tool_mass=tool).sel(variant="osc")
    w = 2 * np.pi * F
    M = m + tool
    Zm = c + 1j * (w * M - k / w)                       # Z = c + i(w m - k / w)
    np.testing.assert_allclose(ds.impedance.values, Zm, rtol=1e-13)
    np.testing.assert_allclose(ds.apparent_mass.values, Zm / (1j * w), rtol=1e-13)
    V = F0 / Zm
    np.testing.assert_allclose(ds.velocity.sel(point=1).values, V, rtol=1e-13)
    np.testing.assert_allclose(ds.acceleration.sel(point=1).values, 1j * w * V, rtol=1e-13)
    np.testing.assert_allclose(ds.displacement.sel(point=1).values, V / (1j * w), rtol=1e-13)
    np.testing.assert_allclose(ds.transmissibility.sel(point=1).values, 1.0, rtol=0, atol=0)
    P = 0.5 * c * abs(V) ** 2                           # the damper's mean power, = F0^2 Re(Z) / (2 |Z|^2)
    np.testing.assert_allclose(ds.input_power.values, P, rtol=1e-13)
    np.testing.assert_allclose(ds.input_power.values, F0**2 * c / (2 * abs(Zm) ** 2), rtol=1e-13)
    np.testing.assert_allclose(ds.absorbed.sel(element=1).values, P, rtol=1e-13)
    # the row terms by hand: inertia M a v, loss c v^2, elasticity k z v; forcing F v
    rms = ds.row_rms.sel(point=1)
    Z = V / (1j * w)
    np.testing.assert_allclose(rms.sel(term="inertia"), M * w**2 * abs(Z) * abs(V) / math.sqrt(8), rtol=1e-13)
    np.testing.assert_allclose(rms.sel(term="loss"), c * abs(V) ** 2 * math.sqrt(3 / 8), rtol=1e-13)
    np.testing.assert_allclose(rms.sel(term="elasticity"), k * abs(Z) * abs(V) / math.sqrt(8), rtol=1e-13)
    np.testing.assert_allclose(ds.row_mean.sel(point=1, term="forcing"), P, rtol=1e-13)
    assert ds.exchange_mean.isnull().all()              # no element joins z1 to another point


def _two_mass_by_hand(w, F0):
    """Z1, Z2 of the two-mass chain from the 2x2 inverse written out (Cramer's rule)."""
    m1, m2 = 3.0, 0.4
    z1 = 2e4 + 1j * w * 60.0                            # ground-z1: k + i w c
    z2 = 8e3 + 1j * w * 25.0                            # z1-z2
    d11, d22, d12 = z1 + z2 - w**2 * m1, z2 - w**2 * m2, -z2
    det = d11 * d22 - d12**2
    return -d12 * F0 / det, d11 * F0 / det              # force F0 on z2


def test_two_mass_system_in_closed_form():
    F0 = 50.0
    ds = responses(two_mass(), F, force=F0, tool_mass=0.0).sel(variant="two")
    w = 2 * np.pi * F
    Z1, Z2 = _two_mass_by_hand(w, F0)
    V1, V2 = 1j * w * Z1, 1j * w * Z2
    np.testing.assert_allclose(ds.displacement.sel(point=1), Z1, rtol=1e-12)
    np.testing.assert_allclose(ds.displacement.sel(point=2), Z2, rtol=1e-12)
    # impedance as a ladder: mass m2 in parallel with (element 2 in series with (element 1 || mass m1))
    e1, e2 = 60.0 + 2e4 / (1j * w), 25.0 + 8e3 / (1j * w)       # element impedances F / V [N s/m]
    inner = e1 + 1j * w * 3.0
    ladder = 1j * w * 0.4 + 1.0 / (1.0 / e2 + 1.0 / inner)
    np.testing.assert_allclose(ds.impedance, ladder, rtol=1e-12)
    np.testing.assert_allclose(ds.impedance, F0 / V2, rtol=1e-12)
    np.testing.assert_allclose(ds.transmissibility.sel(point=1), V1 / V2, rtol=1e-12)
    np.testing.assert_allclose(ds.absorbed.sel(element=1), 0.5 * 60.0 * abs(V1) ** 2, rtol=1e-12)
    np.testing.assert_allclose(ds.absorbed.sel(element=2), 0.5 * 25.0 * abs(V2 - V1) ** 2, rtol=1e-12)
    np.testing.assert_allclose(ds.input_power, 0.5 * np.real(F0 * np.conj(V2)), rtol=1e-12)
    np.testing.assert_allclose(ds.absorbed_segment.sel(segment="shoulder-arm"), ds.absorbed.sel(element=1))
    np.testing.assert_allclose(ds.absorbed_segment.sel(segment="hand-tool"), ds.absorbed.sel(element=2))
    assert ds.absorbed_segment.sel(segment="elbow-forearm-wrist").isnull().all()
    # exchange terms of row 1 with element 2 (z1-z2): -c v2 v1 and -k z2 v1, in mean
    ex = ds.exchange_mean.sel(point=1, element=2)
    np.testing.assert_allclose(ex.sel(via="damper"), -0.5 * 25.0 * np.real(V2 * np.conj(V1)), rtol=1e-12)
    np.testing.assert_allclose(ex.sel(via="spring"), -0.5 * 8e3 * np.real(Z2 * np.conj(V1)), rtol=1e-12)
    assert ds.exchange_mean.sel(element=1).isnull().all()       # ground-z1 exchanges with no point


def test_instantaneous_row_balance_from_time_samples():
    """The row terms rebuilt in time, mean + Re(ac e^{2iwt}), against the products of the time signals."""
    ds = responses(two_mass(), [25.9], force=50.0, tool_mass=0.0).sel(variant="two", frequency=25.9)
    w = 2 * np.pi * 25.9
    t = np.linspace(0, 2 / 25.9, 41)
    sig = lambda X: np.imag(X * np.exp(1j * w * t))  # noqa: E731
    z1, z2 = sig(complex(ds.displacement.sel(point=1))), sig(complex(ds.displacement.sel(point=2)))
    v1, v2 = sig(complex(ds.velocity.sel(point=1))), sig(complex(ds.velocity.sel(point=2)))
    a1 = sig(complex(ds.acceleration.sel(point=1)))
    term = lambda name: (float(ds.row_mean.sel(point=1, term=name))  # noqa: E731
                         + np.real(complex(ds.row_ac.sel(point=1, term=name)) * np.exp(2j * w * t)))
    np.testing.assert_allclose(term("inertia"), 3.0 * a1 * v1, atol=1e-12 * np.abs(3.0 * a1 * v1).max())
    np.testing.assert_allclose(term("loss"), 85.0 * v1 * v1, atol=1e-12 * np.abs(85.0 * v1 * v1).max())
    np.testing.assert_allclose(term("elasticity"), 2.8e4 * z1 * v1, atol=1e-12 * np.abs(2.8e4 * z1 * v1).max())
    spring = (float(ds.exchange_mean.sel(point=1, element=2, via="spring"))
              + np.real(complex(ds.exchange_ac.sel(point=1, element=2, via="spring")) * np.exp(2j * w * t)))
    np.testing.assert_allclose(spring, -8e3 * z2 * v1, atol=1e-12 * np.abs(8e3 * z2 * v1).max())
    total = sum(term(n) for n in ("inertia", "loss", "elasticity")) + spring + (
        float(ds.exchange_mean.sel(point=1, element=2, via="damper"))
        + np.real(complex(ds.exchange_ac.sel(point=1, element=2, via="damper")) * np.exp(2j * w * t)))
    np.testing.assert_allclose(total, 0.0, atol=1e-11 * np.abs(2.8e4 * z1 * v1).max())   # row 1: no force


# ----------------------------------------------------------------------------- limits
def test_apparent_mass_tends_to_drive_mass_at_high_frequency():
    for name in ("iso10068-z", "dong2007-v2"):
        model = harmonic.load(name, tool_mass=1.5)
        ds = responses(model, [1e5, 1e6], tool_mass=1.5).sel(variant=name)
        mass = model.points[model.drive_index].mass + 1.5
        err = np.abs(ds.apparent_mass.values / mass - 1)
        assert err[0] < 1e-3 and err[1] < err[0] / 9          # -> the drive mass, as 1/w
        # the first-order term: M_app = m_d + C_dd / (i w) + O(1/w^2)
        _, C, _ = model_arrays(model)
        first = mass + C[model.drive_index, model.drive_index] / (1j * 2 * np.pi * ds.frequency.values)
        assert (np.abs(ds.apparent_mass.values / first - 1) < err / 100).all()


def test_impedance_of_grounded_spring_at_low_frequency():
    spring = Model(name="spring", id="spring", drive="z1", points=(Point("z1", "m", 0.01),),
                   elements=(Element(("ground", "z1"), k=1e4, c=0.0),), tool_mass=0.0)
    f = np.array([1e-3, 1e-2])
    w = 2 * np.pi * f
    ds = responses(spring, f, tool_mass=0.0).sel(variant="spring")
    np.testing.assert_allclose(ds.impedance.values * 1j * w / 1e4, 1.0, rtol=1e-8)   # Z -> k / (i w)
    # a catalog model: the static stiffness at the drive point 1 / (K^-1)_dd
    model = harmonic.load("dong2007-v1", tool_mass=0.0)
    _, _, K = model_arrays(model)
    k_static = 1.0 / np.linalg.inv(K)[model.drive_index, model.drive_index]
    ds = responses(model, [1e-4], tool_mass=0.0).sel(variant="dong2007-v1")
    np.testing.assert_allclose(np.real(ds.impedance * 1j * 2 * np.pi * 1e-4 / k_static), 1.0, rtol=1e-5)


# ----------------------------------------------------------------------------- random networks
@settings(max_examples=30, deadline=None)
@given(networks(max_points=5), st.lists(frequencies, min_size=1, max_size=4, unique=True))
def test_balance_on_random_networks(model, freqs):
    ds = responses(model, sorted(freqs), force=10.0, tool_mass=model.tool_mass)
    b = balance(ds)
    assert float(b.global_relative.max()) <= 1e-10                          # input = sum absorbed
    assert float(b.row_relative.max()) <= 1e-10                             # every row, at every instant
    assert float(abs(b.rows_to_global).max() / ds.input_power.max()) <= 1e-10
    assert (ds.absorbed >= 0).all() and (ds.input_power >= 0).all()


@settings(max_examples=30, deadline=None)
@given(networks(max_points=5), frequencies, st.data())
def test_reciprocity_on_random_networks(model, f, data):
    """Force at i, motion at j equals force at j, motion at i (symmetric dynamic stiffness)."""
    i = data.draw(st.integers(0, model.n - 1))
    j = data.draw(st.integers(0, model.n - 1))
    m, C, K = model_arrays(model)
    w = np.array([2 * np.pi * f])
    Hi, Hj = unit_response(m, C, K, w, i), unit_response(m, C, K, w, j)
    scale = max(abs(Hi[0, j]), abs(Hj[0, i]), np.abs(Hi).max() * 1e-3)
    assert abs(Hi[0, j] - Hj[0, i]) <= 1e-10 * scale


@settings(max_examples=30, deadline=None)
@given(networks(max_points=5), st.lists(frequencies, min_size=1, max_size=4, unique=True),
       st.floats(0.1, 100.0))
def test_prescribed_acceleration_reproduced_on_random_networks(model, freqs, A):
    ds = responses(model, sorted(freqs), acceleration=A, tool_mass=model.tool_mass).sel(variant="random")
    d = model.drive_index + 1
    np.testing.assert_allclose(np.abs(ds.acceleration.sel(point=d)), A, rtol=1e-12)
    b = balance(ds.expand_dims("variant"))
    assert float(b.global_relative.max()) <= 1e-10
    # the same as the prescribed force F0(f) at each frequency: powers scale with F0^2
    for f, F0 in zip(ds.frequency.values, ds.force_amplitude.values):
        one = responses(model, [f], force=float(F0), tool_mass=model.tool_mass).sel(variant="random")
        np.testing.assert_allclose(one.absorbed.values[0], ds.absorbed.sel(frequency=f).values, rtol=1e-12)


# ----------------------------------------------------------------------------- acceleration in sweep and study
def test_sweep_and_study_with_acceleration_scale_powers_with_force_squared():
    f = [16.0, 90.0]
    acc = harmonic.sweep("all", f, acceleration=20.0)
    assert acc.attrs["excitation"] == "acceleration" and acc.attrs["acceleration"] == 20.0
    assert "force_amplitude" not in acc.attrs
    for v in acc.variant.values:
        d = int(acc.drive_point.sel(variant=v))
        w = 2 * np.pi * acc.frequency
        np.testing.assert_allclose(np.abs(acc.displacement.sel(variant=v, point=d) * w**2), 20.0, rtol=1e-12)
        for fi, F0 in zip(f, acc.force_amplitude.sel(variant=v).values):
            ref = harmonic.sweep(v, [fi], force=float(F0))
            for k in ("inertia", "loss", "elasticity", "total", "share"):
                got = acc[k].sel(variant=v, frequency=fi).values
                np.testing.assert_allclose(got[..., :ref[k].sizes.get("point", 1)] if got.ndim else got,
                                           ref[k].sel(variant=v, frequency=fi).values, rtol=1e-12)
    r = responses("all", f, acceleration=20.0)
    np.testing.assert_allclose(r.force_amplitude, acc.force_amplitude, rtol=1e-12)
    win = harmonic.sweep("iso10068-z", f, acceleration=20.0, window=30.0)
    F0 = win.force_amplitude.sel(variant="iso10068-z").values
    for fi, x in zip(f, F0):
        ref = harmonic.sweep("iso10068-z", [fi], force=float(x), window=30.0)
        np.testing.assert_allclose(win.total.sel(frequency=fi), ref.total.sel(frequency=fi), rtol=1e-12)
    st_ = study("iso10068-z", f, vary={"tool_mass": [0.0, 6.0]}, acceleration=20.0)
    np.testing.assert_allclose(st_.total.sel(tool_mass=6.0), acc.total.sel(variant=["iso10068-z"]), rtol=1e-12)
    np.testing.assert_allclose(st_.force_amplitude.sel(tool_mass=6.0), acc.force_amplitude.sel(variant=["iso10068-z"]),
                               rtol=1e-12)


# ----------------------------------------------------------------------------- segments
def test_catalog_elements_get_the_papers_three_segments():
    for name in harmonic.catalog.names():
        segs = element_segments(harmonic.load(name))
        assert set(segs) == {"shoulder-arm", "elbow-forearm-wrist", "hand-tool"}, name
    ds = responses("all", [16.0, 60.0])
    np.testing.assert_allclose(ds.absorbed_segment.sum("segment"), ds.input_power, rtol=1e-12)
    assert ds.element_id.sel(variant="iso10068-z").values.tolist()[:3] == ["ground-z1", "z1-z2", "z2-z3"]
    assert ds.element_id.sel(variant="iso10068-z").values.tolist()[3:] == ["", ""]
    assert ds.absorbed.sel(variant="iso10068-z", element=[4, 5]).isnull().all()
    assert ds.element_between.sel(variant="dong2007-v1", element=4).item() == "z2-z4"


def _file(segment=None, extra=""):
    element = {"between": ["z1", "z2"], "k": 8e3, "c": 25.0}
    if segment is not None:
        element["segment"] = segment
    return {"name": "t", "drive": "z2",
            "points": {"z1": {"label": "a", "mass": 3.0, "segment": "shoulder-arm"},
                       "z2": {"label": "b", "mass": 0.4, "segment": "hand-tool"}},
            "elements": [{"between": ["ground", "z1"], "k": 2e4, "c": 60.0}, element]}


def test_element_segment_override_and_unknown_segment():
    assert element_segments(parse_model(_file())) == ("shoulder-arm", "hand-tool")
    model = parse_model(_file("elbow-forearm-wrist"))
    assert element_segments(model) == ("shoulder-arm", "elbow-forearm-wrist")
    ds = responses(model, [30.0])
    assert ds.element_segment.values.tolist() == [["shoulder-arm", "elbow-forearm-wrist"]]
    assert ds.absorbed_segment.sel(segment="hand-tool").isnull().all()
    with pytest.raises(ModelError, match=r"^elements.z1-z2.segment must be one of shoulder-arm, elbow-forearm-wrist, "
                                         r"hand-tool, got 'wrist'$"):
        parse_model(_file("wrist"))


def test_segment_rule_ties_and_unassigned():
    # z3-z4 joins two points equally far from ground: the end nearer the drive wins
    pts = (Point("z1", "a", 1.0, "shoulder-arm"), Point("z2", "b", 1.0, "elbow-forearm-wrist"),
           Point("z3", "c", 1.0, "elbow-forearm-wrist"), Point("z4", "d", 1.0, "hand-tool"), Point("z5", "e", 1.0))
    els = (Element(("ground", "z1"), 1e4, 1.0), Element(("z1", "z2"), 1e4, 1.0), Element(("z1", "z3"), 1e4, 1.0),
           Element(("z2", "z4"), 1e4, 1.0), Element(("z3", "z2"), 1e4, 1.0), Element(("z4", "z5"), 1e4, 1.0))
    model = Model(name="m", drive="z4", points=pts, elements=els)
    assert element_segments(model) == ("shoulder-arm", "elbow-forearm-wrist", "elbow-forearm-wrist", "hand-tool",
                                       "elbow-forearm-wrist", "")


# ----------------------------------------------------------------------------- input errors, files
@pytest.mark.parametrize("kwargs, message", [
    ({"force": 100.0, "acceleration": 9.81}, "give either force or acceleration, not both (force 100, "
                                             "acceleration 9.81)"),
    ({"acceleration": 0.0}, "acceleration must be > 0 and finite, got 0.0"),
    ({"acceleration": -1.0}, "acceleration must be > 0 and finite, got -1.0"),
    ({"acceleration": float("nan")}, "acceleration must be > 0 and finite, got nan"),
    ({"acceleration": float("inf")}, "acceleration must be > 0 and finite, got inf"),
])
@pytest.mark.parametrize("function", [responses, harmonic.sweep, study])
def test_bad_excitation(function, kwargs, message):
    with pytest.raises(HarmonicError) as info:
        function("iso10068-z", [16.0], **kwargs)
    assert str(info.value) == message


def test_study_cannot_vary_force_with_acceleration():
    with pytest.raises(HarmonicError, match="'force' cannot be varied with a prescribed acceleration"):
        study("iso10068-z", [16.0], vary={"force": [1.0, 2.0]}, acceleration=1.0)


def test_responses_round_trip_through_netcdf(tmp_path):
    ds = responses("all", [16.0, 90.0], acceleration=5.0)
    back = io.read(io.write(ds, tmp_path / "r.nc"))
    xr.testing.assert_identical(back, ds)
    with xr.open_dataset(tmp_path / "r.nc", engine="h5netcdf") as raw:
        assert raw.impedance.dims == ("variant", "frequency", "complex")
        assert raw.exchange_ac.attrs["complex_encoding"] == "real_imag"


def test_every_variable_has_long_name_and_units():
    ds = responses("all", [16.0])
    for name, var in ds.data_vars.items():
        assert var.attrs.get("long_name") and var.attrs.get("units") is not None, name
    b = balance(ds)
    for name, var in b.data_vars.items():
        assert var.attrs.get("long_name") and var.attrs.get("units"), name


# ----------------------------------------------------------------------------- the time-domain cross-check
def test_time_domain_flows_agree_with_the_closed_forms():
    """validation.simulate's own input and absorbed powers (late window) and its energy balance from rest."""
    from validation.biodynamics import QUICK, TOLERANCE, flows_crosscheck

    r = flows_crosscheck(QUICK)
    assert r.attrs["cases"] >= 5
    assert any(str(v).startswith("random") for v in r.variant.values)
    assert any(str(v).startswith(("iso", "dong")) for v in r.variant.values)
    for name in ("input_power", "absorbed", "energy_balance"):
        assert float(abs(r[name]).max()) <= TOLERANCE, name
    assert r.absorbed.notnull().sum() >= 15                       # every element of every case compared


@pytest.mark.portable
def test_committed_biodynamics_report_matches_the_code():
    """Number by number: each cell to one unit of its last printed digit (tests/reportcheck.py says why)."""
    from pathlib import Path

    from reportcheck import assert_numbers_match, committed_block

    from harmonic.reports.biodynamics import tables

    text = (Path(__file__).resolve().parents[1] / "reports" / "biodynamics.md").read_text(encoding="utf-8")
    fresh = tables()
    assert_numbers_match(committed_block(text, fresh), fresh,
                         name="reports/biodynamics.md (python -m harmonic.reports.biodynamics)")


def test_compare_of_an_acceleration_sweep_sweeps_the_reference_at_the_same_acceleration():
    """Without the reference in the Dataset, compare sweeps it with the prescribed acceleration (not a force)."""
    f = [16.0, 90.0]
    alone = harmonic.compare(harmonic.sweep("dong2007-v2", f, acceleration=10.0, tool_mass=0.0))
    both = harmonic.compare(harmonic.sweep(["iso10068-z", "dong2007-v2"], f, acceleration=10.0, tool_mass=0.0))
    np.testing.assert_allclose(alone.relative_error.sel(variant="dong2007-v2"),
                               both.relative_error.sel(variant="dong2007-v2"), rtol=1e-12)
