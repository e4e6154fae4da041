"""``harmonic responses``, ``harmonic impedance``, ``--acceleration`` in sweep and study, plotting response files."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import xarray as xr

from harmonic import io
from harmonic.cli import main
from harmonic.quantities import THIRD_OCTAVES
from harmonic.responses import responses


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_responses_writes_netcdf_equal_to_the_api(tmp_path, capsys):
    path = tmp_path / "r.nc"
    code, out, err = run(capsys, "responses", "--variants", "iso10068-z,dong2007-v2", "--frequencies", "16", "90",
                         "--acceleration", "10peak", "--tool-mass", "0", "--out", str(path))
    assert code == 0 and err == "" and f"wrote {path}" in out
    ds = io.read(path)
    ref = responses("iso10068-z,dong2007-v2", [16.0, 90.0], acceleration=10.0, tool_mass=0.0)
    xr.testing.assert_identical(ds, ref)


def test_responses_csv_is_tidy(tmp_path, capsys):
    path = tmp_path / "r.csv"
    assert run(capsys, "responses", "--variants", "iso10068-z", "--frequencies", "16", "--out", str(path))[0] == 0
    rows = list(csv.DictReader(path.open()))
    ref = responses("iso10068-z", [16.0]).sel(variant="iso10068-z", frequency=16.0)
    assert list(rows[0]) == list(io.CSV_COLUMNS) and {r["frequency_Hz"] for r in rows} == {"16.0"}
    assert {r["tool_mass_kg"] for r in rows} == {"6.0"}
    by = {(r["quantity"], r["element_id"] or r["segment"] * (r["quantity"] == "absorbed_segment")): float(r["value"])
          for r in rows}
    assert by[("impedance_modulus", "")] == pytest.approx(abs(complex(ref.impedance)), rel=1e-15)
    assert by[("absorbed", "z2-z3")] == pytest.approx(float(ref.absorbed.sel(element=3)), rel=1e-15)
    assert by[("absorbed_segment", "hand-tool")] == pytest.approx(float(ref.absorbed_segment.sel(segment="hand-tool")))
    assert ("absorbed", "") not in by                                  # padding left out
    assert {r["units"] for r in rows if r["quantity"] == "input_power"} == {"W"}


@pytest.mark.parametrize("argv, message", [
    (["responses", "--force", "100", "--acceleration", "9.81"], "argument --acceleration: not allowed with argument "
                                                                 "--force"),
    (["responses", "--acceleration", "0"], "argument --acceleration: must be > 0 and finite, got '0'"),
    (["responses", "--acceleration", "-2"], "argument --acceleration: must be > 0 and finite, got '-2'"),
    (["responses", "--acceleration", "nan"], "must be > 0 and finite, got 'nan'"),
    (["responses", "--acceleration", "inf"], "must be > 0 and finite, got 'inf'"),
    (["sweep", "--force", "100", "--acceleration", "9.81"], "not allowed with argument --force"),
    (["sweep", "--acceleration", "inf"], "must be > 0 and finite, got 'inf'"),
    (["study", "--force", "100", "--acceleration", "9.81", "--frequencies", "16"], "not allowed with argument --force"),
    (["study", "--acceleration", "-1", "--frequencies", "16"], "argument --acceleration: must be > 0 and finite, got '-1'"),
    (["study", "--acceleration", "1", "--vary", "force=1,2", "--frequencies", "16"], "'force' cannot be varied"),
    (["impedance", "--frequencies", "0"], "must be > 0 and finite, got '0'"),
    (["responses", "--variants", "nope"], "unknown variant"),
])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, *argv, *(["--out", "x.nc"] if argv[0] != "impedance" else []))
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("harmonic: error: ") and message in err, err
    assert list(tmp_path.iterdir()) == []


def test_unknown_element_segment_in_a_model_file(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "arm.toml").write_text('name = "arm"\ndrive = "z1"\n[points.z1]\nlabel = "hand"\nmass = 1.0\n'
                                       '[[elements]]\nbetween = ["ground", "z1"]\nk = 1e4\nc = 10\n'
                                       'segment = "elbow"\n')
    code, out, err = run(capsys, "responses", "--variants", "arm.toml", "--frequencies", "16")
    assert code == 2 and err == ("harmonic: error: arm.toml: elements.ground-z1.segment must be one of shoulder-arm, "
                                 "elbow-forearm-wrist, hand-tool, got 'elbow'\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.toml"]


def test_impedance_table_and_json(capsys):
    code, out, err = run(capsys, "impedance", "--variants", "iso10068-z,dong2007-v1")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert len(lines) == 2 + len(THIRD_OCTAVES) and lines[2].split()[0] == "10" and lines[-1].split()[0] == "500"
    code, out, _ = run(capsys, "impedance", "--variants", "iso10068-z", "--json", "--frequencies", "16", "100")
    data = json.loads(out)
    z = responses("iso10068-z", [16.0, 100.0], tool_mass=0.0).impedance.sel(variant="iso10068-z").values
    np.testing.assert_allclose(data["variants"]["iso10068-z"]["modulus"], np.abs(z), rtol=1e-6)
    np.testing.assert_allclose(data["variants"]["iso10068-z"]["phase"], np.degrees(np.angle(z)), atol=1e-6)


def test_sweep_and_study_acceleration_from_the_cli(tmp_path, capsys):
    code, out, _ = run(capsys, "sweep", "--variants", "iso10068-z", "--frequencies", "16", "90", "--acceleration",
                       "10peak", "--out", str(tmp_path / "s.nc"))
    assert code == 0 and "prescribed acceleration 10 m/s^2 peak (7.071 rms)" in out
    ds = io.read(tmp_path / "s.nc")
    assert ds.attrs["excitation"] == "acceleration" and ds.force_amplitude.dims == ("variant", "frequency")
    w = 2 * np.pi * ds.frequency
    np.testing.assert_allclose(np.abs(ds.displacement.sel(point=3) * w**2), 10.0, rtol=1e-12)
    code, out, _ = run(capsys, "study", "--variants", "iso10068-z", "--frequencies", "16", "--vary",
                       "tool_mass=0,6", "--acceleration", "14.142135623730951peak", "--quiet", "--out",
                       str(tmp_path / "t.nc"))
    assert code == 0
    st = io.read(tmp_path / "t.nc")
    np.testing.assert_allclose(st.total.sel(tool_mass=6.0), 2 * ds.total.sel(frequency=[16.0]), rtol=1e-12)


@pytest.mark.parametrize("command", ["sweep", "responses", "study", "respond"])
def test_a_bare_acceleration_is_rms_and_says_so(command, capsys):
    """ISO 5349 states vibration as rms: --acceleration 10 is 10 m/s^2 rms, a peak of 10 sqrt(2); --help says it."""
    from harmonic.cli.options import amplitude

    assert amplitude("--acceleration", default="rms")("10") == 10 * np.sqrt(2)
    assert amplitude("--acceleration", default="rms")("10rms") == amplitude("--acceleration", default="rms")(
        f"{float(10 * np.sqrt(2))!r}peak")
    assert amplitude("--force", default="peak")("200") == 200.0
    code, out, _ = run(capsys, command, "--help")
    text = " ".join(out.split())
    assert "10rms an rms value" in text or "a bare number or 10rms is an rms value" in text
    if command != "respond":
        assert "F0" in text and "peak" in text
    assert "--tool-mass" in text and "(default: 6, the paper's tool)" in text


def test_plot_dispatches_a_responses_file(tmp_path, capsys):
    path = tmp_path / "r.nc"
    assert run(capsys, "responses", "--fmin", "5", "--fmax", "800", "--points", "20", "--out", str(path))[0] == 0
    code, out, err = run(capsys, "plot", str(path))
    assert code == 0 and err == ""
    assert sorted(p.name for p in (tmp_path / "r-figures").iterdir()) == [
        "absorbed-segments.png", "apparent-mass.png", "impedance.png", "power.png", "transmissibility.png"]


@pytest.mark.parametrize("command", ["responses", "impedance"])
def test_help_has_examples_and_exits_0(capsys, command):
    code, out, err = run(capsys, command, "--help")
    assert code == 0 and err == "" and "examples:" in out and f"harmonic {command}" in out
    code, out, _ = run(capsys, "--help")
    assert command in out
