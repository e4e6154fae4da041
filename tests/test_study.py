"""Parameter axes: harmonic.study equals a plain loop of harmonic.sweep over Model.with_parameters."""

import itertools
import re

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic import HarmonicError
from harmonic.study import study

F = [16.0, 30.0, 60.0, 90.0]
VARS = ("inertia", "loss", "elasticity", "total", "share", "displacement")


def _loop_equal(ds, variant, values, *, f=F, window=None, force=200.0, tool_mass=6.0, select=None, rtol=1e-12):
    """Compare one cell of a study with a sweep of the model built by with_parameters."""
    model = harmonic.load(variant, tool_mass=tool_mass)
    params = {k: v for k, v in values.items() if k not in ("force", "tool_mass")}
    tm = values.get("tool_mass", tool_mass)
    ref = harmonic.sweep(model.with_parameters(**params), f, force=values.get("force", force), tool_mass=tm,
                         window=window).isel(variant=0)
    cell = ds.sel(variant=variant).isel(select or {})
    n = model.n
    for var in VARS:
        a, b = cell[var].values, ref[var].values
        if a.ndim == 2:
            assert np.isnan(a[:, n:]).all()
            a, b = a[:, :n], b[:, :n]
        np.testing.assert_allclose(a, b, rtol=rtol, atol=0, err_msg=f"{variant} {values} {var}")


def test_outer_grid_equals_loop_steady():
    tm = np.array([1.0, 6.0, 12.0])
    m2 = np.array([0.5, 0.85, 1.2])
    ds = study("all", F, vary={"tool_mass": tm, "z2.mass": m2})
    assert ds.total.dims == ("variant", "tool_mass", "z2.mass", "frequency")
    assert ds.inertia.dims == ("variant", "tool_mass", "z2.mass", "frequency", "point")
    for variant in harmonic.PAPER:
        for i, j in itertools.product(range(3), range(3)):
            _loop_equal(ds, variant, {"tool_mass": tm[i], "z2.mass": m2[j]},
                        select={"tool_mass": i, "z2.mass": j})


def test_zip_and_force_axis_equals_loop_window():
    case = {"ground-z1.k": xr.DataArray([2000.0, 15000.0], dims="case"),
            "z1-z2.c": xr.DataArray([100.0, 300.0], dims="case"),
            "force": [100.0, 250.0]}
    ds = study(["iso10068-z", "dong2007-v2"], [16.0, 90.0], vary=case, window=300.0)
    assert ds.total.dims == ("variant", "case", "force", "frequency")
    assert ds["ground-z1.k"].dims == ("case",)
    for variant in ("iso10068-z", "dong2007-v2"):
        for i, j in itertools.product(range(2), range(2)):
            values = {"ground-z1.k": float(case["ground-z1.k"][i]), "z1-z2.c": float(case["z1-z2.c"][i]),
                      "force": case["force"][j]}
            _loop_equal(ds, variant, values, f=[16.0, 90.0], window=300.0, select={"case": i, "force": j},
                        rtol=1e-12)


def test_scalar_value_adds_no_dim_and_equals_sweep():
    ds = study("dong2007-v1", F, vary={"z3-z4.k": 40000.0})
    assert ds.total.dims == ("variant", "frequency")
    _loop_equal(ds, "dong2007-v1", {"z3-z4.k": 40000.0})


def test_no_vary_equals_sweep_identically_in_values():
    ds = study("all", F, window=300.0)
    ref = harmonic.sweep("all", F, window=300.0)
    for var in VARS:
        np.testing.assert_allclose(ds[var].values, ref[var].values, rtol=1e-12, equal_nan=True)
    for c in ("point_name", "point_id", "point_segment", "model_name", "drive_point"):
        assert (ds[c].values == ref[c].values).all()
    for var in VARS:
        assert ds[var].attrs == ref[var].attrs
    assert ds.attrs["measure"] == "window" and ds.attrs["window"] == 300.0


def test_power_scales_with_force_squared():
    ds = study("all", F, vary={"force": [50.0, 100.0]})
    ratio = ds.total.isel(force=1) / ds.total.isel(force=0)
    np.testing.assert_allclose(ratio.values, 4.0, rtol=1e-12)


def test_missing_parameter_gives_nan_for_that_variant_only():
    ds = study("all", [16.0], vary={"z4.mass": [0.03, 0.05]})
    assert np.isnan(ds.total.sel(variant="iso10068-z")).all()
    assert np.isfinite(ds.total.sel(variant="dong2007-v2")).all()
    assert ds.attrs["missing_parameters"] == "iso10068-z:z4.mass"


def test_per_variant_values_from_a_variant_dim():
    da = xr.DataArray([[2.0, 3.0], [4.0, 5.0]], dims=("variant", "case"),
                      coords={"variant": ["dong2007-v2", "iso10068-z"]})
    ds = study(["iso10068-z", "dong2007-v2"], [30.0], vary={"tool_mass": da})
    assert ds["tool_mass"].sel(variant="iso10068-z").values.tolist() == [4.0, 5.0]
    _loop_equal(ds, "iso10068-z", {"tool_mass": 5.0}, f=[30.0], select={"case": 1})
    _loop_equal(ds, "dong2007-v2", {"tool_mass": 2.0}, f=[30.0], select={"case": 0})


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(0.5, 20.0), min_size=1, max_size=3),
       st.lists(st.floats(1e3, 1e5), min_size=1, max_size=3))
def test_random_grids_equal_loop(tool_masses, k3):
    ds = study("iso10068-z", [10.0, 100.0], vary={"tool_mass": xr.DataArray(tool_masses, dims="a"),
                                                  "z2-z3.k": xr.DataArray(k3, dims="b")})
    for i, j in itertools.product(range(len(tool_masses)), range(len(k3))):
        _loop_equal(ds, "iso10068-z", {"tool_mass": tool_masses[i], "z2-z3.k": k3[j]}, f=[10.0, 100.0],
                    select={"a": i, "b": j})


@pytest.mark.parametrize("vary, message", [
    ({"z9.mass": [1.0]}, "vary: unknown parameter 'z9.mass'"),
    ({"z1.mass": [1.0, -1.0]}, "vary['z1.mass'] must be > 0 and finite, got -1.0"),
    ({"z1-z2.k": [np.nan]}, "vary['z1-z2.k'] must be >= 0 and finite, got nan"),
    ({"ground-z1.c": [-3.0]}, "vary['ground-z1.c'] must be >= 0 and finite, got -3.0"),
    ({"force": [0.0]}, "vary['force'] must be > 0 and finite, got 0.0"),
    ({"tool_mass": [[1.0, 2.0]]}, "vary['tool_mass'] must be 1-D"),
    ({"tool_mass": "heavy"}, "vary['tool_mass'] must be a number, an array or a DataArray"),
    ({"tool_mass": xr.DataArray([1.0], dims="frequency")}, "reserved dim 'frequency'"),
    ({"tool_mass": []}, "vary['tool_mass'] must be 1-D"),
])
def test_errors_are_one_line_and_name_the_parameter(vary, message):
    with pytest.raises(HarmonicError) as exc:
        study("iso10068-z", [16.0], vary=vary)
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("kwargs, message", [
    ({"window": -1.0}, "window must be > 0"),
    ({"force": 0.0}, "study['force'] must be > 0"),
    ({"frequency": [0.0]}, "frequency must be finite and > 0"),
    ({"variants": "nope"}, "unknown variant 'nope'"),
])
def test_other_input_errors(kwargs, message):
    args = {"variants": "iso10068-z", "frequency": [16.0], **kwargs}
    with pytest.raises(HarmonicError, match=message.replace("[", r"\[").replace("]", r"\]")):
        study(args.pop("variants"), args.pop("frequency"), **args)


# ----------------------------------------------------------------------------- the CLI

def test_cli_grid_writes_netcdf_equal_to_study(tmp_path, capsys):
    from harmonic import io
    from harmonic.cli.study import main

    out = tmp_path / "grid.nc"
    assert main(["--variants", "iso10068-z,dong2007-v2", "--fmin", "10", "--fmax", "100", "--points", "5",
                 "--log", "--vary", "tool_mass=1:12:4", "--vary", "z2-z3.c=20,30", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "dims: variant=2, tool_mass=4, z2-z3.c=2, frequency=5, point=4" in text
    back = io.read(out)
    ref = study("iso10068-z,dong2007-v2", np.geomspace(10, 100, 5),
                vary={"tool_mass": np.linspace(1, 12, 4), "z2-z3.c": [20.0, 30.0]})
    for var in VARS:
        np.testing.assert_array_equal(back[var].values, ref[var].values)
    assert xr.open_dataset(out).displacement.dims[-1] == "complex"


def test_cli_montecarlo_equals_api(tmp_path, capsys):
    from harmonic import io
    from harmonic.montecarlo import montecarlo
    from harmonic.cli.study import main

    out = tmp_path / "mc.nc"
    assert main(["--monte-carlo", "40", "--cv", "0.1", "--seed", "9", "--out", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    ref = montecarlo("all", harmonic.PAPER_FREQUENCIES, samples=40, spread=0.1, seed=9)
    np.testing.assert_array_equal(io.read(out).total.values, ref.total.values)


@pytest.mark.parametrize("argv, message", [
    (["--vary", "tool_mass=1:2"], "give NAME=START:STOP:COUNT"),
    (["--vary", "tool_mass=1:2:0"], "COUNT must be >= 1"),
    (["--vary", "z9.k=1,2"], "unknown parameter 'z9.k'"),
    (["--vary", "tool_mass=1,2", "--monte-carlo", "5"], "cannot be combined"),
    (["--frequencies", "16", "--fmin", "5"], "not both"),
    (["--fmin", "100", "--fmax", "10"], "need 0 < fmin <= fmax"),
    (["--out", "study.csv"], "unknown file suffix '.csv'"),
    (["--out", "/no/such/dir/x.nc"], "does not exist"),
    (["--monte-carlo", "0"], "samples must be a positive integer"),
    (["--workers", "1", "--scheduler", "tcp://x:1"], "not both"),
])
def test_cli_errors(argv, message):
    from harmonic.cli.study import main

    with pytest.raises(HarmonicError, match=re.escape(message)):
        main(argv + ["--quiet"])


def test_cli_help_and_standalone_exit_code():
    import subprocess
    import sys

    from harmonic.cli.study import build_parser

    text = build_parser().format_help()
    assert text.startswith("usage: harmonic study") and "--vary tool_mass=1:12:12" in text
    r = subprocess.run([sys.executable, "-m", "harmonic.cli.study", "--vary", "bad", "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == ["harmonic: error: --vary 'bad': give NAME=START:STOP:COUNT "
                                             "or NAME=V1,V2,..."]


def test_report_generator_writes_markdown_and_figures(tmp_path):
    from harmonic.reports.study import build_report

    path = build_report(tmp_path, samples=20, seed=1)
    text = path.read_text()
    for needle in ("## 1. Power vs tool mass", "## 2. Table 5 under person-to-person spread",
                   "## 3. Most influential parameters", "Variant II stays the closest to ISO in",
                   "| V2 | 2 / 2.1 / **"):
        assert needle in text
    for name in ("toolmass", "montecarlo", "sensitivity"):
        png = tmp_path / f"design-study-{name}.png"
        assert png.stat().st_size > 10_000 and f"({png.name})" in text
