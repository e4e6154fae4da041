"""NetCDF and CSV files of sweeps: exact round trip, tidy CSV, atomic writes, one-line errors."""

import csv
import os

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic import io
from harmonic.errors import HarmonicError


@pytest.fixture(scope="module")
def ds():
    # a 3-point and a 4-point model: NaN padding, strings, complex values, the window attrs
    return harmonic.sweep(["iso10068-z", "dong2007-v2"], [16.0, 30.0, 250.0], window=300.0)


def test_netcdf_round_trip_is_identical(ds, tmp_path):
    path = io.write(ds, tmp_path / "sweep.nc")
    back = io.read(path)
    xr.testing.assert_identical(back, ds)
    assert back.attrs == ds.attrs
    assert back.displacement.dtype == complex
    assert np.array_equal(back.displacement.values, ds.displacement.values, equal_nan=True)


def test_open_sweep_is_read():
    assert io.open_sweep is io.read


def test_plain_xarray_opens_the_file(ds, tmp_path):
    path = io.write(ds, tmp_path / "sweep.nc")
    with xr.open_dataset(path) as raw:
        assert raw.attrs == ds.attrs
        assert raw.displacement.dims == ("variant", "frequency", "point", "complex")
        assert raw.displacement.attrs["complex_encoding"] == "real_imag"
        assert list(raw.complex.values) == ["real", "imag"]
        np.testing.assert_array_equal(raw.displacement.values[..., 1], ds.displacement.values.imag)
        xr.testing.assert_identical(io.decode(raw.load()), ds)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.complex_numbers(allow_nan=False, allow_infinity=False, max_magnitude=1e300),
                min_size=1, max_size=6))
def test_encode_decode_inverse(values):
    d = xr.Dataset({"z": ("f", np.array(values, dtype=complex), {"units": "m"}),
                    "x": ("f", np.arange(len(values), dtype=float))})
    xr.testing.assert_identical(io.decode(io.encode(d)), d)


def test_csv_is_tidy_long_form(ds, tmp_path):
    path = io.write(ds, tmp_path / "sweep.csv")
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == list(io.CSV_COLUMNS)
    # 3 frequencies x ((3 + 4 points) x 4 quantities + 2 totals); ISO's missing 4th point is left out
    assert len(rows) == 3 * (7 * 4 + 2)
    row = next(r for r in rows if r["variant"] == "dong2007-v2" and r["frequency_Hz"] == "30.0"
               and r["point"] == "4" and r["quantity"] == "loss")
    assert row["point_name"] == "Hand-tool" and row["segment"] == "hand-tool" and row["units"] == "W"
    assert float(row["value"]) == float(ds.loss.sel(variant="dong2007-v2", frequency=30.0, point=4))
    share = next(r for r in rows if r["variant"] == "dong2007-v2" and r["frequency_Hz"] == "30.0"
                 and r["point"] == "4" and r["quantity"] == "share")
    assert float(share["value"]) == float(ds.share.sel(variant="dong2007-v2", frequency=30.0, point=4))
    assert share["units"] == "%"
    assert row["measure"] == "window 300 s" and row["tool_mass_kg"] == "6.0" and row["result"] == "sweep"
    assert not any(r["variant"] == "iso10068-z" and r["point"] == "4" for r in rows)


def test_unknown_suffix_writes_nothing(ds, tmp_path):
    with pytest.raises(HarmonicError, match=r"unknown file suffix '\.xlsx'"):
        io.write(ds, tmp_path / "sweep.xlsx")
    assert os.listdir(tmp_path) == []


def test_missing_directory_is_one_line_error(ds, tmp_path):
    with pytest.raises(HarmonicError, match="cannot write") as info:
        io.write(ds, tmp_path / "no" / "such" / "sweep.nc")
    assert "\n" not in str(info.value)
    with pytest.raises(HarmonicError, match="does not exist"):
        io.check_target(tmp_path / "no" / "sweep.nc")


def test_directory_as_target_is_error(ds, tmp_path):
    (tmp_path / "d.nc").mkdir()
    with pytest.raises(HarmonicError, match="is a directory"):
        io.write(ds, tmp_path / "d.nc")


@pytest.mark.parametrize("name", ["sweep.nc", "sweep.csv"])
def test_failed_write_leaves_no_file_and_keeps_the_old_one(ds, tmp_path, monkeypatch, name):
    target = tmp_path / name
    target.write_text("old content")

    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(io.writer, "encode", boom)
    monkeypatch.setattr(io.csv, "_csv_frames", boom)
    with pytest.raises(RuntimeError, match="disk on fire"):
        io.write(ds, target)
    assert target.read_text() == "old content"
    assert os.listdir(tmp_path) == [name]  # no temporary file left


def test_failed_first_write_leaves_nothing(ds, tmp_path, monkeypatch):
    monkeypatch.setattr(io.writer, "encode", lambda d: (_ for _ in ()).throw(OSError(28, "No space left on device")))
    with pytest.raises(HarmonicError, match="no space left on device"):
        io.write(ds, tmp_path / "sweep.nc")
    assert os.listdir(tmp_path) == []


def test_read_errors_name_the_file(tmp_path):
    with pytest.raises(HarmonicError, match="not found"):
        io.read(tmp_path / "missing.nc")
    (tmp_path / "table.csv").write_text("a,b\n")
    with pytest.raises(HarmonicError, match="only read NetCDF"):
        io.read(tmp_path / "table.csv")
    (tmp_path / "junk.nc").write_text("this is not NetCDF")
    with pytest.raises(HarmonicError, match="not a readable NetCDF"):
        io.read(tmp_path / "junk.nc")


def test_missing_h5py_is_one_line_error(ds, tmp_path, monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "h5py", None)
    with pytest.raises(HarmonicError, match="need the h5py package"):
        io.write(ds, tmp_path / "s.nc")
    assert os.listdir(tmp_path) == []


def test_written_files_get_the_usual_permissions(tmp_path):
    """Atomic writes go through mkstemp (0600); the result must be 0666 less the umask, or keep its old mode."""
    import stat

    old = os.umask(0o022)
    try:
        ds = harmonic.sweep("iso10068-z", [16.0])
        for name in ("sweep.nc", "sweep.csv"):
            path = io.write(ds, tmp_path / name)
            assert stat.S_IMODE(os.stat(path).st_mode) == 0o644
        os.chmod(tmp_path / "sweep.nc", 0o600)            # an existing file keeps its mode
        io.write(ds, tmp_path / "sweep.nc")
        assert stat.S_IMODE(os.stat(tmp_path / "sweep.nc").st_mode) == 0o600
    finally:
        os.umask(old)
