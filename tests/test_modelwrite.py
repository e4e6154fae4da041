"""Model.to_toml / harmonic.save_model: a fitted model is a model file that loads back identically."""

from __future__ import annotations

import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic import Element, HarmonicError, Model, Point

from strategies import networks


@pytest.mark.parametrize("name", harmonic.names())
def test_catalog_round_trip(name, tmp_path):
    m = harmonic.load(name, tool_mass=0.0)
    back = harmonic.load(harmonic.save_model(m, tmp_path / f"{name}.toml"), tool_mass=0.0)
    assert back.parameters() == m.parameters()
    assert (back.name, back.source, back.drive, back.labels) == (m.name, m.source, m.drive, m.labels)
    assert [p.segment for p in back.points] == [p.segment for p in m.points]


text = st.text(st.characters(blacklist_categories=("Cc", "Cs")), min_size=1, max_size=12)


@settings(max_examples=40)
@given(networks(max_points=5), st.floats(1e-300, 1e300), text, text)
def test_any_model_round_trips_to_identical_parameters(model, scale, label, name):
    """Every double (shortest repr), every label and id text, element names that differ from 'a-b'."""
    ids = [f"{label}{i}" for i in range(model.n)]
    rename = dict(zip(model.point_ids, ids))
    points = tuple(Point(rename[p.id], label, p.mass * scale, p.segment) for p in model.points)
    elements = tuple(Element(tuple(rename.get(e, e) for e in el.between), el.k / scale, el.c * 3.0, f"{name}{i}")
                     for i, el in enumerate(model.elements))
    try:
        m = Model(name=name, drive=rename[model.drive], points=points, elements=elements, tool_mass=model.tool_mass,
                  source=label)
    except HarmonicError:
        return                                                     # an overflow to inf: not a model
    import tomllib

    back = harmonic.modelfile.parse_model(tomllib.loads(m.to_toml()), tool_mass=m.tool_mass)
    assert back.parameters() == m.parameters() and back.point_ids == m.point_ids and back.name == m.name


def test_save_model_is_atomic_and_checks_its_target(tmp_path, monkeypatch):
    path = tmp_path / "fitted.toml"
    path.write_text("old")
    import importlib

    def broken(tmp, target):
        raise OSError("disk full")

    monkeypatch.setattr(importlib.import_module("harmonic.io.atomic"), "publish", broken)
    with pytest.raises(OSError):
        harmonic.save_model(harmonic.load("iso10068-z"), path)
    assert path.read_text() == "old" and sorted(os.listdir(tmp_path)) == ["fitted.toml"]
    monkeypatch.undo()
    with pytest.raises(HarmonicError, match="must end in .toml"):
        harmonic.save_model(harmonic.load("iso10068-z"), tmp_path / "fitted.txt")
    with pytest.raises(HarmonicError, match="does not exist"):
        harmonic.save_model(harmonic.load("iso10068-z"), tmp_path / "no" / "fitted.toml")
