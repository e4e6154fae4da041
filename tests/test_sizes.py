"""Requests sized before they run (issue 14, item 4), CSV and Zarr files (item 9), the API/CLI edges of item 11.

Rule: a result that cannot fit in the available memory is refused within a second,
in one line naming the size needed, the size available and what to do, exit 2; a
file declaring huge arrays is refused before they are read.
"""

import csv
import time
import warnings

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings, strategies as st

import harmonic
from harmonic import HarmonicError, io
from harmonic.cli import main
from harmonic.engine.window import TOLERANCE


@pytest.fixture()
def cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


# ----------------------------------------------------------------------------- 4. sizes
def test_a_billion_frequencies_are_refused_at_once(cwd, capsys):
    start = time.perf_counter()
    assert main(["sweep", "--points", "1000000000"]) == 2
    assert time.perf_counter() - start < 1.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "1000000000 frequencies" in err and "TB of memory" in err
    assert "available" in err and "fewer frequencies" in err
    assert list(cwd.iterdir()) == []


def test_library_sweep_is_sized_before_allocating(monkeypatch):
    from harmonic import limits

    monkeypatch.setattr(limits, "available_memory", lambda: 10**7)
    start = time.perf_counter()
    with pytest.raises(HarmonicError, match=r"sweep \(5 variants x 20000 frequencies x 4 points\) needs 12[0-9] MB of "
                                            r"memory, 10 MB available"):
        harmonic.sweep("all", np.geomspace(1, 1000, 20000), window=300.0)
    assert time.perf_counter() - start < 1.0
    assert harmonic.sweep("all", np.geomspace(1, 1000, 2000)).sizes["frequency"] == 2000


def test_a_tiny_file_declaring_huge_arrays_is_not_read(cwd, capsys):
    h5py = pytest.importorskip("h5py")
    ds = harmonic.sweep("iso10068-z", [16.0, 30.0])
    io.write(ds, cwd / "s.nc")
    with h5py.File(cwd / "s.nc", "a") as f:          # a chunked array of 8 TB, never written: the file stays small
        f.create_dataset("huge", shape=(10**12,), dtype="f8", chunks=(1024,))
    assert (cwd / "s.nc").stat().st_size < 100_000
    with pytest.raises(HarmonicError, match=r"reading .*s\.nc.* needs 8 TB of memory"):
        io.read(cwd / "s.nc")
    assert main(["plot", "s.nc"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "8 TB" in err and "available" in err
    assert not (cwd / "s-figures").exists()


# ----------------------------------------------------------------------------- 9. CSV and Zarr
def _reference_rows(ds):
    """The tidy rows one by one, the numbers as doubles: the definition the polars writer must reproduce exactly."""
    measure = "window 300 s" if ds.attrs.get("measure") == "window" else ds.attrs["measure"]
    head = lambda v: ["sweep", str(v), 6.0, f"sine force {ds.attrs['force_amplitude']:g} N peak", measure]  # noqa: E731
    for v in ds.variant.values:
        for f in ds.frequency.values:
            yield [*head(v), float(f), "total", "", "", "", "", "", float(ds.total.sel(variant=v, frequency=f)), "W"]
            for k in ("inertia", "loss", "elasticity", "share"):
                for p in ds.point.values:
                    one = ds.sel(variant=v, frequency=f, point=p)
                    if np.isnan(float(one[k])):
                        continue
                    yield [*head(v), float(f), k, str(int(p)), str(one.point_name.item()), "", "",
                           str(one.point_segment.item()), float(one[k]), "%" if k == "share" else "W"]


def _parsed(path):
    """The rows of a tidy CSV file as read back by :mod:`csv`, numbers parsed to doubles."""
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    return rows[0], [[float(x) if i in (2, 5, 12) else x for i, x in enumerate(r)] for r in rows[1:]]


def test_csv_is_the_tidy_table_exactly(tmp_path):
    ds = harmonic.sweep(["iso10068-z", "dong2007-v3"], [1.5, 16.0, 333.25], window=300.0)
    ds = ds.assign_coords(point_name=ds.point_name.copy(data=np.where(ds.point_name == "Fingers", "50% grip",
                                                                     ds.point_name)))
    header, rows = _parsed(io.write(ds, tmp_path / "s.csv"))
    assert header == list(io.csv.CSV_COLUMNS)
    assert rows == list(_reference_rows(ds))          # every number the identical double
    assert any(r[8] == "50% grip" for r in rows)


def test_csv_quotes_names_that_need_it(tmp_path):
    ds = harmonic.sweep("dong2007-v2", [16.0, 30.0])
    odd = 'Hand, "palm"\nside'
    ds = ds.assign_coords(point_name=ds.point_name.copy(data=np.where(ds.point_name == "Fingers", odd,
                                                                     ds.point_name)))
    path = io.write(ds, tmp_path / "s.csv")
    header, rows = _parsed(path)
    assert rows == list(_reference_rows(ds)) and sum(r[8] == odd for r in rows) == 8
    assert path.read_text().splitlines()[1].startswith("sweep,dong2007-v2,6.0,sine force 200 N peak,steady,16.0,")


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(min_value=0.0, allow_nan=False, allow_infinity=False), min_size=9, max_size=9))
def test_csv_numbers_read_back_to_the_same_double(tmp_path_factory, values):
    """Any finite power, share or frequency (subnormals and 1e308 included) is written so that it reads back exactly."""
    ds = harmonic.sweep("iso10068-z", [16.0])
    power = np.array(values).reshape(3, 1, 1, 3)
    ds = ds.assign({k: ds[k].copy(data=power[i]) for i, k in enumerate(("inertia", "loss", "elasticity"))})
    ds = ds.assign(share=ds.share.copy(data=power[0, :, :, ::-1].copy()))
    ds = ds.assign_coords(frequency=[max(values[0], 1e-300)])
    _, rows = _parsed(io.write(ds, tmp_path_factory.mktemp("csv") / "s.csv"))
    assert rows == list(_reference_rows(ds))


def test_csv_in_pieces_equals_one_piece():
    import polars as pl

    ds = harmonic.sweep("all", np.geomspace(1, 1000, 37))
    whole = pl.concat(list(io.csv._csv_frames(ds)))
    pieces = list(io.csv._csv_frames(ds, rows_per_chunk=100))
    assert len(pieces) > 5 and pl.concat(pieces).equals(whole)
    assert sum(p.height for p in pieces) == whole.height == 37 * (19 * 4 + 5)


def test_zarr_round_trip(tmp_path):
    pytest.importorskip("zarr")
    ds = harmonic.sweep(["iso10068-z", "dong2007-v2"], [16.0, 30.0, 250.0], window=300.0)
    path = io.write(ds, tmp_path / "s.zarr")
    xr.testing.assert_identical(io.read(path), ds)
    io.write(ds.isel(frequency=[0]), path)           # replaces the old store whole
    assert io.read(path).sizes["frequency"] == 1
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == ["s.zarr"]   # + versions


# ----------------------------------------------------------------------------- 11. API and CLI edges
def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: harmonic") and "commands:" in err


def test_compare_reads_a_saved_sweep(cwd, capsys):
    assert main(["sweep", "--frequencies", "16", "30", "60", "90", "--window", "300", "--out", "s.nc"]) == 0
    capsys.readouterr()
    assert main(["compare", "s.nc", "--json"]) == 0
    import json

    got = json.loads(capsys.readouterr().out)
    assert got["variants"]["dong2007-v2"]["relative_error"] == pytest.approx([2.1, 46.8, 13.7, 2.2], abs=0.06)
    assert main(["compare", "s.nc", "--frequencies", "30"]) == 0
    assert "30 Hz" in capsys.readouterr().out
    assert main(["compare", "s.nc", "--frequencies", "31"]) == 2
    assert "31 Hz is not in 's.nc'" in capsys.readouterr().err
    assert main(["compare", "s.nc", "--window", "300"]) == 2
    assert "--window does not apply to a saved sweep" in capsys.readouterr().err


@pytest.mark.parametrize("argv, fragment", [
    (["sweep", "--frequencies", "16", "30", "--linear"], "--linear spaces --fmin/--fmax/--points"),
    (["sweep", "--frequencies", "16", "30", "--log"], "--log spaces"),
    (["sweep", "--frequencies", "16", "30", "16"], "frequency 16.0 Hz is given twice"),
    (["compare", "--frequencies", "90", "90"], "frequency 90.0 Hz is given twice"),
])
def test_cli_refusals(cwd, capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err
    assert list(cwd.iterdir()) == []


def test_window_below_the_accuracy_limit_warns_in_one_line(cwd, capsys):
    assert main(["sweep", "--variants", "iso10068-z", "--frequencies", "1", "--window", "1e-4", "--out",
                 "w.nc"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("harmonic: warning: --window 0.0001 s is 0.0001 periods at 1 Hz")
    assert main(["sweep", "--variants", "iso10068-z", "--frequencies", "1", "--window", "0.01", "--out",
                 "w.nc"]) == 0
    assert capsys.readouterr().err == ""


def test_a_models_own_tool_mass_stands_unless_given():
    own = harmonic.load("iso10068-z", tool_mass=0.5)
    ref = harmonic.sweep("iso10068-z", [16.0], tool_mass=0.5)
    ds = harmonic.sweep(own, [16.0])
    assert ds.attrs["tool_mass"] == 0.5
    xr.testing.assert_identical(ds.total, ref.total)
    assert harmonic.sweep(own, [16.0], tool_mass=2.0).attrs["tool_mass"] == 2.0
    assert harmonic.sweep("iso10068-z", [16.0]).attrs["tool_mass"] == 6.0         # catalog: the paper's 6 kg
    assert harmonic.load("iso10068-z").tool_mass == 6.0
    mixed = harmonic.sweep(["iso10068-x", own], [16.0])
    assert list(mixed.attrs["tool_mass"]) == [6.0, 0.5]
    from harmonic.cli.compare import compare_text

    assert "tool mass 6/0.5 kg" in compare_text(harmonic.compare(mixed, reference="iso10068-x"))


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(force="200"), "force must be a number, got '200'"),
    (dict(frequency=[True]), "frequency must be numbers in Hz, got True"),
    (dict(frequency=["16"]), "frequency must be numbers in Hz, got '16'"),
    (dict(tool_mass="6"), "tool_mass must be a number"),
    (dict(window=np.float64(-1.0)), "got -1.0"),
])
def test_library_refuses_text_and_bool(kwargs, fragment):
    args = {"frequency": [16.0]} | kwargs
    with pytest.raises(HarmonicError) as exc:
        harmonic.sweep("iso10068-z", **args)
    assert fragment in str(exc.value) and "np.float64" not in str(exc.value)


def test_validation_says_when_the_late_window_has_not_settled():
    from validation.simulate import UnsettledWarning, simulate

    with pytest.warns(UnsettledWarning, match="iso10068-x at 37 Hz has not settled in 4 s"):
        ds = simulate("iso10068-x", 37.0, 4.0, settings="paper")
    assert not bool(ds.settled.squeeze())
    assert "where settled" in ds.total_late.attrs["long_name"] or "where settled" in ds.loss_late.attrs["long_name"]
    osc = harmonic.Model(name="osc", id="osc", drive="z1", points=(harmonic.Point("z1", "mass", 1.0),),
                         elements=(harmonic.Element(("ground", "z1"), k=4000.0, c=20.0),), tool_mass=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnsettledWarning)
        assert bool(simulate(osc, 10.0, 5.0, tool_mass=0.0, settings="paper").settled.squeeze())


# ----------------------------------------------------------------------------- 10. progress
def test_long_sweeps_show_a_bar_on_a_terminal_only(cwd, capsys, monkeypatch):
    import sys

    from harmonic.cli import sweep as cli

    monkeypatch.setitem(cli._COST, "window", 0.05)                 # pretend each frequency takes long
    argv = ["sweep", "--variants", "iso10068-z,dong2007-v2", "--fmin", "10", "--fmax", "100", "--points", "30",
            "--window", "300"]
    assert main([*argv, "--out", "quiet.nc"]) == 0                  # off a terminal: no bar
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main([*argv, "--out", "quiet.nc", "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    assert main([*argv, "--out", "bar.nc"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("\rsweep:") and "Hz/s" in err             # the bar over the frequencies, on stderr
    assert "writing" not in err                                     # a write of < 2 s shows none
    one = harmonic.sweep(["iso10068-z", "dong2007-v2"], np.geomspace(10, 100, 30), window=300.0)
    # Pieces joined = one sweep: the same variables, coordinates and attributes, and the same numbers to the
    # window measure's guaranteed accuracy. Not bit for bit: a piece is a smaller batch, which takes other
    # SIMD/BLAS paths (on an AVX2 or older CPU the last bits differ, measured 3e-15). Each result is within
    # window.TOLERANCE (1e-11, its rounding-error guard) of the exact value, so the two within twice that.
    got = io.read("bar.nc")
    xr.testing.assert_allclose(got, one, rtol=2 * TOLERANCE, atol=0)
    assert got.attrs == one.attrs and all(got[k].attrs == one[k].attrs for k in one.variables)


def test_csv_write_shows_progress_over_the_bytes(tmp_path, monkeypatch):
    import functools

    seen = []
    monkeypatch.setattr(io.atomic, "_bar", lambda total, path: seen.append)
    monkeypatch.setattr(io.csv, "_csv_frames", functools.partial(io.csv._csv_frames, rows_per_chunk=3000))
    path = io.write(harmonic.sweep("all", np.geomspace(1, 1000, 400)), tmp_path / "s.csv", progress=True)
    sizes = seen[:-1]
    assert seen[-1] is None and len(sizes) > 5                  # one update a piece, then closed
    assert sizes == sorted(sizes) and sizes[-1] == path.stat().st_size
