"""Gloves: with_glove, the palm/handle transmissibility (closed form, time domain), its weighted value, TOML block."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic import Element, HarmonicError, Model, ModelError, Point
from harmonic.fitkernel import model_curve
from harmonic.glove import glove_of, with_glove
from harmonic.glovetr import FLAT_H, FLAT_M, Spectrum, glove_transmissibility
from harmonic.modelfile import parse_model, to_toml
from harmonic.weighting import wh

from strategies import log_uniform, networks

MH, KH, CH = 0.5, 2e4, 60.0       # a one-mass hand


def hand(tool_mass=1.0):
    return Model(name="one", id="one", drive="z1", points=(Point("z1", "hand", MH),),
                 elements=(Element(("ground", "z1"), KH, CH),), tool_mass=tool_mass)


def closed_form(f, k, c):
    """TR = (k + i w c) / (k + k_h - w^2 m_h + i w (c + c_h)) (row of the palm, force on the handle)."""
    w = 2 * np.pi * np.asarray(f)
    return (k + 1j * w * c) / (k + KH - w**2 * MH + 1j * w * (c + CH))


def test_structure():
    g = with_glove(hand(), k=1e5, c=50.0, mass=0.05)
    assert g.point_ids == ("z1", "handle") and g.drive == "handle" and g.tool_mass == 1.0
    M, C, K = g.matrices()
    assert np.allclose(M, np.diag([MH, 0.05 + 1.0]))            # tool mass and glove mass on the handle
    assert np.allclose(K, [[KH + 1e5, -1e5], [-1e5, 1e5]])
    assert np.allclose(C, [[CH + 50.0, -50.0], [-50.0, 50.0]])


def test_one_mass_hand_closed_form_through_responses():
    f = np.array([10.0, 31.5, 80.0, 200.0, 500.0, 1250.0])
    g = with_glove(hand(), k=1e5, c=50.0)
    ds = harmonic.responses(g, f, acceleration=10.0).sel(variant=g.id)
    tr = ds.transmissibility.sel(point=1).values                 # V_palm / V_handle
    assert np.allclose(tr, closed_form(f, 1e5, 50.0), rtol=1e-13, atol=0)


@settings(max_examples=30)
@given(networks(max_points=4), log_uniform(1e3, 1e7), log_uniform(0.1, 1e3), st.floats(0.0, 0.5),
       st.floats(0.1, 10.0), st.floats(5.0, 1500.0))
def test_transmissibility_does_not_depend_on_the_handle_mass(model, k, c, mass, tool_mass, f):
    """The palm row of D H = e_h has no right-hand side: H_p / H_h is free of the handle's mass (tool + glove)."""
    a = with_glove(harmonic.load(model, tool_mass=tool_mass), k=k, c=c, mass=mass)
    b = with_glove(harmonic.load(model, tool_mass=3.0 * tool_mass), k=k, c=c, mass=2.0 * mass + 0.1)
    palm = model.drive_index
    ta = model_curve(a, "transmissibility", [f], point=palm)
    tb = model_curve(b, "transmissibility", [f], point=palm)
    assert np.allclose(ta, tb, rtol=1e-9, atol=0)


def test_time_domain_transmissibility():
    """validation.simulate (DOP853 from rest) of the gloved one-mass hand: the late window's sine amplitudes."""
    from validation.fitting import glove_time_domain

    g = with_glove(hand(), k=1e5, c=50.0, mass=0.05)
    f = np.array([40.0, 160.0])
    tr, left = glove_time_domain(g, f, duration=2.5)
    assert left.max() < 1e-12
    assert np.allclose(tr, closed_form(f, 1e5, 50.0), rtol=1e-9, atol=0)


def test_weighted_transmissibility_closed_form():
    g = with_glove(hand(), k=1e5, c=50.0)
    spec = Spectrum((31.5, 63.0, 125.0), (1.0, 2.0, 0.5), "test")
    a = np.array(spec.acceleration) * np.abs(wh(np.array(spec.frequency)))
    tr = np.abs(closed_form(spec.frequency, 1e5, 50.0))
    exact = np.sqrt(np.sum((a * tr) ** 2) / np.sum(a**2))
    assert glove_transmissibility(g, spec) == pytest.approx(exact, rel=1e-13)
    assert glove_transmissibility(g, "M") == glove_transmissibility(g, FLAT_M)
    assert glove_transmissibility(g, "H") < glove_transmissibility(g, "M") < 2.0


def test_flat_spectra_are_labelled_flat():
    assert FLAT_M.frequency[0] == 31.5 and FLAT_M.frequency[-1] == 200.0
    assert FLAT_H.frequency[0] == 200.0 and FLAT_H.frequency[-1] == 1250.0
    for s in (FLAT_M, FLAT_H):
        assert "FLAT" in s.label and "NOT the standard" in s.label and len(set(s.acceleration)) == 1


@pytest.mark.parametrize("call, message", [
    (lambda: with_glove(hand(), k=0.0, c=1.0), "glove.k must be > 0"),
    (lambda: with_glove(hand(), k=1e5, c=-1.0), "glove.c must be >= 0 and finite, got -1.0"),
    (lambda: with_glove(hand(), k=float("nan"), c=1.0), "glove.k must be >= 0 and finite, got nan"),
    (lambda: with_glove(hand(tool_mass=0.0), k=1e5, c=1.0), "glove.mass is 0 and tool_mass is 0"),
    (lambda: with_glove(with_glove(hand(), k=1e5, c=1.0), k=1e5, c=1.0), "already has a point 'handle'"),
    (lambda: glove_transmissibility(hand(), "M"), "needs a model made by with_glove"),
    (lambda: glove_transmissibility(with_glove(hand(), k=1e5, c=1.0), "Q"), "spectrum must be a Spectrum, 'M' or 'H'"),
    (lambda: Spectrum((10.0, 20.0), (1.0,)), "Spectrum.acceleration has 1 values for 2 frequencies"),
    (lambda: Spectrum((10.0, 10.0), (1.0, 1.0)), "frequency 10.0 Hz is given twice"),
    (lambda: Spectrum((10.0,), (0.0,)), "not all 0"),
])
def test_bad_glove_input(call, message):
    with pytest.raises(HarmonicError) as err:
        call()
    assert message in str(err.value) and "\n" not in str(err.value)


def test_zero_mass_point_only_on_a_drive_with_tool_mass():
    ok = Model(name="x", drive="z1", points=(Point("z1", "a", 0.0),), elements=(Element(("ground", "z1"), 1.0, 1.0),),
               tool_mass=1.0)
    assert ok.masses[0] == 0.0
    with pytest.raises(ModelError, match="only the drive point may have no mass"):
        Model(name="x", drive="z2", points=(Point("z1", "a", 0.0), Point("z2", "b", 1.0)),
              elements=(Element(("ground", "z1"), 1.0, 1.0), Element(("z1", "z2"), 1.0, 1.0)), tool_mass=1.0)
    with pytest.raises(ModelError, match="only the drive point may have no mass"):
        harmonic.load(ok, tool_mass=0.0)
    with pytest.raises(ModelError, match="must be > 0 and finite, got -1.0"):
        Point("z1", "a", -1.0)


# ------------------------------------------------------------------ TOML


def test_glove_block_in_a_model_file(tmp_path):
    text = harmonic.load("iso10068-z").to_toml() + "\n[glove]\nk = 2e5\nc = 80.0\nmass = 0.05\n"
    path = tmp_path / "gloved.toml"
    path.write_text(text)
    g = harmonic.load(path, tool_mass=2.0)
    expected = with_glove(harmonic.load("iso10068-z", tool_mass=2.0), k=2e5, c=80.0, mass=0.05)
    assert g.parameters() == expected.parameters() and g.drive == "handle" and g.point_ids[-1] == "handle"
    assert glove_of(g)[1] == {"k": 2e5, "c": 80.0, "mass": 0.05}
    assert "[glove]" in g.to_toml()
    assert harmonic.load(harmonic.save_model(g, tmp_path / "again.toml"), tool_mass=2.0).parameters() == g.parameters()


@pytest.mark.parametrize("block, message", [
    ("[glove]\nk = 2e5\n", "glove.c is missing"),
    ("[glove]\nk = 2e5\nc = 1.0\nspring = 3\n", "glove: unknown key 'spring'"),
    ("glove = 3\n", "glove must be a table"),
    ("[glove]\nk = 0\nc = 1.0\n", "glove.k must be > 0"),
])
def test_bad_glove_block(tmp_path, block, message):
    path = tmp_path / "bad.toml"
    text = harmonic.load("iso10068-z").to_toml()
    path.write_text(text.replace('drive = "z3"\n', 'drive = "z3"\n' + block) if block.startswith("glove =")
                    else text + "\n" + block)
    with pytest.raises(HarmonicError) as err:
        harmonic.load(path)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_gloved_model_file_through_parse_model():
    g = with_glove(harmonic.load("dong2007-v1"), k=3e5, c=20.0, mass=0.0)
    import tomllib

    back = parse_model(tomllib.loads(to_toml(g)), tool_mass=g.tool_mass)
    assert back.parameters() == g.parameters() and back.point_ids == g.point_ids
