"""Hostile inputs (issue 14, items 7 and 8): model files and sweep files that try to hang, crash or mislead.

Rules: model files are regular files of bounded size, errors are one line, assembly
is linear in the number of elements; plot and compare check the dtype, dims and
units of what they read.
"""

import os
import stat

import numpy as np
import pytest

import harmonic
from harmonic import Element, HarmonicError, Model, ModelError, Point, io, limits
from harmonic.assemble import assemble, element_ends
from harmonic.cli import main
from harmonic.modelfile import MAX_BYTES

from test_errors import GOOD  # noqa: E402  (the same two-mass model file)


def one_line(exc_info, *fragments):
    message = str(exc_info.value)
    assert "\n" not in message and "Traceback" not in message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


# ----------------------------------------------------------------------------- 7. model files
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX FIFO")
def test_fifo_model_file_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "f.toml"
    os.mkfifo(fifo)
    with pytest.raises(ModelError) as exc:          # would block forever if opened for reading plainly
        harmonic.load(fifo)
    one_line(exc, "f.toml", "not a regular file")


def test_device_model_file_is_refused():
    with pytest.raises(ModelError) as exc:
        harmonic.load("/dev/zero")
    one_line(exc, "/dev/zero", "not a regular file")


def test_model_file_size_is_limited(tmp_path):
    big = tmp_path / "big.toml"
    big.write_text(GOOD + "# " + "x" * MAX_BYTES + "\n")
    with pytest.raises(ModelError) as exc:
        harmonic.load(big)
    one_line(exc, "big.toml", str(MAX_BYTES))


def test_a_1e5_point_model_file_is_refused_in_one_line(tmp_path):
    lines = ['name = "huge"', 'drive = "p0"']
    lines += [f"[points.p{i}]\nlabel = 'x'\nmass = 1" for i in range(100_000)]
    path = tmp_path / "huge.toml"
    path.write_text("\n".join(lines))
    assert main(["sweep", "--variants", str(path), "--frequencies", "16"]) == 2


def test_deep_nesting_is_a_one_line_error(tmp_path):
    path = tmp_path / "deep.toml"
    path.write_text("name = " + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(ModelError) as exc:
        harmonic.load(path)
    one_line(exc, "deep.toml", "nested too deeply")


def test_directory_and_binary_model_files(tmp_path):
    (tmp_path / "d.toml").mkdir()
    with pytest.raises(ModelError) as exc:
        harmonic.load(tmp_path / "d.toml")
    one_line(exc, "is a directory")
    (tmp_path / "b.toml").write_bytes(b"name = \"\xff\xfe\"\n")
    with pytest.raises(ModelError) as exc:
        harmonic.load(tmp_path / "b.toml")
    one_line(exc, "not UTF-8")


@pytest.mark.parametrize("old, new, where", [
    ('[points.z2]', '[points."z\\u0000"]', "points."),
    ('label = "arm"', 'label = "a\\u0000rm"', "points.z1.label"),
    ('name = "two masses"', 'name = "two\\nmasses"', "name"),
    ('between = ["z1", "z2"]', 'between = ["z1", "z2"]\nname = "e\\u0007"', "elements."),
])
def test_control_characters_in_ids_and_labels_are_refused(tmp_path, old, new, where):
    path = tmp_path / "m.toml"
    path.write_text(GOOD.replace(old, new))
    with pytest.raises(ModelError) as exc:
        harmonic.load(path)
    one_line(exc, where, "control characters")


def test_nul_in_a_point_id_from_python():
    with pytest.raises(ModelError) as exc:
        Point("z\x001", "x", 1.0)
    one_line(exc, "control characters")


def test_element_field_names_follow_one_convention(tmp_path):
    """``elements.<id>.<key>``: the name, else a-b from the ends, else #position (never elements[0])."""
    cases = [(GOOD.replace("k = 1000", "k = -1"), "elements.ground-z1.k"),
             (GOOD.replace('between = ["z1", "z2"]', 'between = ["z1"]'), "elements.#2.between"),
             (GOOD.replace("c = 3", "c = 3\nname = 'wrist'\ncolour = 1"), "elements.wrist: unknown key"),
             (GOOD.replace("k = 5000\n", ""), "elements.z1-z2.k is missing")]
    for text, fragment in cases:
        (tmp_path / "m.toml").write_text(text)
        with pytest.raises(ModelError) as exc:
            harmonic.load(tmp_path / "m.toml")
        one_line(exc, fragment)
        assert "elements[" not in str(exc.value)


def _chain(n: int) -> Model:
    points = tuple(Point(f"p{i}", "x", 1.0 + i % 3) for i in range(n))
    elements = (Element(("ground", "p0"), k=1e4, c=10.0),) + tuple(
        Element((f"p{i}", f"p{i + 1}"), k=1e4 + i, c=1.0 + i % 5) for i in range(n - 1))
    return Model(name="chain", id=f"chain{n}", drive=f"p{n - 1}", points=points, elements=elements)


def test_scatter_assembly_equals_the_dense_product_with_batches():
    rng = np.random.default_rng(1)
    model = harmonic.load("dong2007-v1")
    B = model.incidence()
    k = rng.uniform(1, 1e4, (3, 2, len(model.elements)))
    c = rng.uniform(0, 10, (len(model.elements),))
    m, C, K = assemble(model.masses, k, c, model.ends(), drive=model.drive_index, tool_mass=[1.0, 2.0])
    np.testing.assert_allclose(K, np.einsum("ei,...e,ej->...ij", B, k, B), rtol=1e-15, atol=0)
    np.testing.assert_allclose(C, B.T @ np.diag(c) @ B, rtol=1e-15, atol=0)
    assert m.shape == (2, 4) and m[1, model.drive_index] == model.masses[model.drive_index] + 2.0
    a, b = element_ends(B, model.n)                      # the dense form gives the same ends
    np.testing.assert_array_equal(np.stack([a, b]), np.stack(model.ends()))


def test_assembly_and_grounding_check_are_linear_in_the_elements():
    """A 3000-point chain builds and assembles without an n x e x n product (the old einsum took minutes)."""
    model = _chain(3000)
    a, b = model.ends()
    m, C, K = assemble(model.masses, model.stiffnesses, model.dampings, (a, b), drive=0)
    assert K.shape == (3000, 3000) and np.count_nonzero(K) == 3000 + 2 * 2999
    np.testing.assert_allclose(K.sum(axis=1)[0], 1e4)      # the ground spring is all that is left in row 0


def test_matrices_of_a_model_too_big_for_memory_are_refused(monkeypatch):
    monkeypatch.setattr(limits, "available_memory", lambda: 10_000_000)
    model = _chain(1000)                                   # 3 x 8 MB of dense matrices
    with pytest.raises(HarmonicError) as exc:
        model.matrices()
    one_line(exc, "chain1000", "1000 points", "available")
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep(model, [16.0])
    one_line(exc, "1000 points", "available")


# ----------------------------------------------------------------------------- 8. files that mislead
@pytest.fixture(scope="module")
def swept():
    return harmonic.sweep(["iso10068-z", "dong2007-v2"], np.geomspace(1, 1000, 20))


@pytest.fixture()
def saved(swept, tmp_path):
    return swept, tmp_path


def _crafted(ds, tmp_path, change, name="x.nc"):
    raw = io.encode(ds)
    raw = change(raw)
    path = tmp_path / name
    raw.to_netcdf(path, engine="h5netcdf")
    return path


@pytest.mark.parametrize("change, fragments", [
    (lambda d: d.assign(total=d.total.astype(str)), ["'total'", "real numbers"]),
    (lambda d: d.assign(total=d.total.assign_attrs(units="kW")), ["'total'", "units 'kW'", "'W'"]),
    (lambda d: d.assign(total=("frequency", d.total.values[0])), ["'total'", "dims (frequency)"]),
    (lambda d: d.assign(share=d.share.assign_attrs(complex_encoding="real_imag")), ["'share'", "complex_encoding"]),
    (lambda d: d.drop_vars("loss"), ["'loss' missing"]),
    (lambda d: d.assign_coords(frequency=-d.frequency), ["frequency", "> 0"]),
])
def test_plot_and_compare_check_what_they_read(saved, change, fragments, capsys):
    ds, tmp_path = saved
    path = _crafted(ds, tmp_path, change)
    for argv in (["plot", str(path)], ["compare", str(path)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("harmonic: error: "), err
        for fragment in fragments:
            assert fragment in err, (fragment, err)
    assert not (tmp_path / "x-figures").exists()


def test_library_compare_on_crafted_data_raises_one_line(saved):
    ds, _ = saved
    for bad in (ds.drop_vars("point_segment"), ds.assign(total=ds.total.astype(str)),
                ds.assign_attrs(measure="nonsense").sel(variant=["dong2007-v2"]), ds.isel(point=0)):
        with pytest.raises(HarmonicError) as exc:
            harmonic.compare(bad)
        one_line(exc)
    with pytest.raises(HarmonicError):
        harmonic.compare(ds, reference=3)


def test_plot_of_a_directory_or_a_fifo_says_so(tmp_path, capsys):
    (tmp_path / "adir").mkdir()
    assert main(["plot", str(tmp_path / "adir")]) == 2
    assert "is a directory" in capsys.readouterr().err
    if hasattr(os, "mkfifo"):
        os.mkfifo(tmp_path / "p.nc")
        assert main(["plot", str(tmp_path / "p.nc")]) == 2
        assert "not a regular file" in capsys.readouterr().err
    assert stat.S_ISDIR(os.stat(tmp_path / "adir").st_mode)
