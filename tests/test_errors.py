"""Every bad input gives a one-line error naming the field and the value."""

import math

import numpy as np

import pytest

import harmonic
from harmonic import Element, HarmonicError, Model, ModelError, Point

GOOD = """\
name = "two masses"
drive = "z2"

[points.z1]
label = "arm"
mass = 1.5

[points.z2]
label = "hand"
mass = 0.2

[[elements]]
between = ["ground", "z1"]
k = 1000
c = 10

[[elements]]
between = ["z1", "z2"]
k = 5000
c = 3
"""


def write(tmp_path, text, name="model.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def one_line_error(exc_info, *fragments):
    message = str(exc_info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


def test_good_file_loads(tmp_path):
    model = harmonic.load(write(tmp_path, GOOD))
    assert model.id == "model" and model.n == 2 and model.drive_index == 1
    assert model.matrices()[0][1, 1] == pytest.approx(6.2)


@pytest.mark.parametrize(
    "old, new, fragments",
    [
        ("mass = 1.5", "mass = -1.5", ["points.z1.mass", "-1.5"]),
        ("mass = 1.5", "mass = 0", ["points.z1.mass", "0"]),
        ("mass = 1.5", "mass = nan", ["points.z1.mass", "nan"]),
        ("mass = 1.5", "mass = inf", ["points.z1.mass", "inf"]),
        ("mass = 1.5", 'mass = "heavy"', ["points.z1.mass", "heavy"]),
        ("k = 1000", "k = -1000", ["elements.ground-z1.k", "-1000"]),
        ("c = 10", "c = nan", ["elements.ground-z1.c", "nan"]),
        ('between = ["z1", "z2"]', 'between = ["z1", "z9"]', ["elements", "z9"]),
        ('between = ["z1", "z2"]', 'between = ["z1", "z1"]', ["between", "z1"]),
        ('between = ["z1", "z2"]', 'between = ["z1"]', ["elements.#2.between"]),
        ('drive = "z2"', 'drive = "z7"', ["drive", "z7"]),
        ("mass = 0.2", "mass = 0.2\ncolour = 'red'", ["points.z2", "colour"]),
        ("c = 3", "c = 3\nstiff = 1", ["elements.z1-z2", "stiff"]),
        ('name = "two masses"', 'name = "two masses"\nauthor = "me"', ["unknown key", "author"]),
        ('label = "arm"\n', "", ["points.z1.label", "missing"]),
        ("k = 5000\n", "", ["elements.z1-z2.k", "missing"]),
        ('drive = "z2"\n', "", ["drive", "missing"]),
        # not tied to ground: z2 joined to z1 only by a damper and z1 to ground only by a damper
        ("k = 1000", "k = 0", ["z1", "not tied to ground"]),
    ],
)
def test_malformed_model_file(tmp_path, old, new, fragments):
    assert old in GOOD
    with pytest.raises(ModelError) as exc:
        harmonic.load(write(tmp_path, GOOD.replace(old, new, 1)))
    one_line_error(exc, "model.toml", *fragments)


def test_disconnected_point(tmp_path):
    text = GOOD + '\n[points.z3]\nlabel = "loose"\nmass = 1.0\n'
    with pytest.raises(ModelError) as exc:
        harmonic.load(write(tmp_path, text))
    one_line_error(exc, "z3", "not tied to ground")


def test_toml_syntax_error_names_the_line(tmp_path):
    with pytest.raises(ModelError) as exc:
        harmonic.load(write(tmp_path, GOOD.replace("k = 5000", "k = = 5000")))
    one_line_error(exc, "model.toml", "TOML syntax error", "line 19")


def test_missing_file():
    with pytest.raises(ModelError) as exc:
        harmonic.load("no/such/model.toml")
    one_line_error(exc, "no/such/model.toml", "not found")


def test_unknown_variant():
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep("dong2007-v9", [16.0])
    one_line_error(exc, "unknown variant", "dong2007-v9")


@pytest.mark.parametrize("freq", [0.0, -5.0, math.nan, math.inf])
def test_bad_frequency(freq):
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep("iso10068-z", [16.0, freq])
    one_line_error(exc, "frequency", str(freq))


@pytest.mark.parametrize(
    "option, value",
    [("force", 0.0), ("force", math.nan), ("force", "strong"), ("tool_mass", -1.0), ("tool_mass", math.inf),
     ("window", 0.0), ("window", -300.0), ("window", math.nan)],
)
def test_bad_options(option, value):
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep("iso10068-z", [16.0], **{option: value})
    one_line_error(exc, option, str(value))


def test_duplicate_variant():
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep(["iso10068-z", "iso10068-z"], [16.0])
    one_line_error(exc, "iso10068-z", "twice")


def test_model_objects_are_validated_too():
    with pytest.raises(ModelError) as exc:
        Point("z1", "arm", -2.0)
    one_line_error(exc, "points.z1.mass", "-2.0")
    with pytest.raises(ModelError) as exc:
        Model(name="x", drive="z1", points=(Point("z1", "arm", 1.0),), elements=())
    one_line_error(exc, "z1", "not tied to ground")
    with pytest.raises(ModelError) as exc:
        Element(("ground", "z1"), k=1.0, c=-1.0)
    one_line_error(exc, "elements.ground-z1.c", "-1.0")


def test_unknown_parameter():
    with pytest.raises(ModelError) as exc:
        harmonic.load("iso10068-z").with_parameters(**{"z9.mass": 1.0})
    one_line_error(exc, "z9.mass")


def test_models_are_immutable():
    model = harmonic.load("iso10068-z")
    with pytest.raises(AttributeError):
        model.tool_mass = 3.0


def test_frequency_error_shows_a_plain_number():
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep("iso10068-z", np.array([0.0]))
    one_line_error(exc, "got 0.0")
    assert "np.float64" not in str(exc.value)


def test_boolean_window_is_refused():
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep("iso10068-z", [16.0], window=True)
    one_line_error(exc, "window", "True")


def test_overflowing_frequency_is_an_error_not_nan():
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep("iso10068-z", [16.0, 1e155])
    one_line_error(exc, "1e+155", "not finite")


def test_undamped_resonance_is_an_error():
    model = Model(name="undamped", drive="z1", points=(Point("z1", "mass", 1.0),),
                  elements=(Element(("ground", "z1"), k=(2 * math.pi) ** 2, c=0.0),), tool_mass=0.0)
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep([model], [1.0], tool_mass=0.0)
    one_line_error(exc, "undamped", "not finite")
