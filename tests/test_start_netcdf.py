"""The NetCDF file of a sweep written from plain arrays is the file written from its Dataset.

:func:`harmonic.io.write_arrays` (h5netcdf directly, no xarray) against
:func:`harmonic.io.write` (xarray's ``to_netcdf``) of the same sweep: read back with
xarray, the Datasets are identical (values, dims, coords, attrs) and so is every
variable's encoding; read with :func:`harmonic.io.read`, the file gives the
Dataset :func:`harmonic.sweep` returns. Bit-equality here is between two
computations in the same process.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import harmonic
from harmonic.cli import main
from harmonic.errors import HarmonicError
from harmonic.sweep import dataset, sweep_arrays

CASES = {
    "paper": dict(variants="all", frequency=[16.0, 30.0, 60.0, 90.0]),
    "window": dict(variants="all", frequency=[16.0, 90.0], window=300.0),
    "masses": dict(variants=["iso10068-z", harmonic.load("dong2007-v2", tool_mass=0.5)], frequency=[5.0, 50.0]),
    "catalog": dict(variants="catalog", frequency=np.geomspace(1.0, 1000.0, 7), force=3.0),
}


def _encoding(var) -> dict:
    return {k: v for k, v in var.encoding.items() if k != "source"}


def _same_files(a, b) -> None:
    with xr.open_dataset(a) as x, xr.open_dataset(b) as y:
        xr.testing.assert_identical(x, y)
        assert list(x.variables) == list(y.variables) and list(x.attrs) == list(y.attrs)
        for name in x.variables:
            assert str(_encoding(x[name])) == str(_encoding(y[name])), name


@pytest.mark.parametrize("case", sorted(CASES))
def test_arrays_and_dataset_write_the_same_file(tmp_path, case):
    parts = sweep_arrays(**CASES[case])
    ds = dataset(parts.data_vars, parts.coords, parts.attrs)
    xr.testing.assert_identical(ds, harmonic.sweep(**CASES[case]))
    harmonic.io.write(ds, tmp_path / "dataset.nc")
    harmonic.io.write_arrays(parts, tmp_path / "arrays.nc")
    _same_files(tmp_path / "dataset.nc", tmp_path / "arrays.nc")
    xr.testing.assert_identical(harmonic.io.read(tmp_path / "arrays.nc"), ds)


def test_the_sweep_command_writes_the_file_of_the_dataset(tmp_path, capsys):
    assert main(["sweep", "--variants", "all", "--points", "50", "--out", str(tmp_path / "cli.nc")]) == 0
    table = capsys.readouterr().out
    ds = harmonic.sweep("all", np.geomspace(1.0, 1000.0, 50))
    harmonic.io.write(ds, tmp_path / "dataset.nc")
    _same_files(tmp_path / "dataset.nc", tmp_path / "cli.nc")
    for v in ds.variant.values:                     # the printed peak: the Dataset's, to the 4 digits shown
        row = next(line for line in table.splitlines() if line.startswith(str(v) + " "))
        assert float(row.split()[1]) == float(f"{float(ds.total.sel(variant=v).max()):.4g}")


def test_write_arrays_takes_nc_only_and_keeps_the_old_file_on_error(tmp_path):
    parts = sweep_arrays("iso10068-z", [16.0])
    with pytest.raises(HarmonicError, match="write_arrays writes .nc"):
        harmonic.io.write_arrays(parts, tmp_path / "a.csv")
    assert not (tmp_path / "a.csv").exists()
    with pytest.raises(HarmonicError, match="does not exist"):
        harmonic.io.write_arrays(parts, tmp_path / "missing" / "a.nc")


def test_a_sweep_past_double_precision_is_refused_in_one_line(tmp_path, capsys):
    """The arrays are not proven finite there: the command checks the Dataset and refuses, writing nothing."""
    out = tmp_path / "big.nc"
    assert main(["sweep", "--variants", "iso10068-z", "--force", "1e300", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("harmonic: error:") and not out.exists()
