"""The same study chunk by chunk on dask, and on a real dask.distributed LocalCluster (processes)."""

import numpy as np
import pytest
import xarray as xr

from harmonic import HarmonicError
from harmonic.montecarlo import montecarlo
from harmonic.study import study

pytest.importorskip("dask.array")

F = np.geomspace(5.0, 500.0, 12)
VARY = {"tool_mass": np.linspace(1.0, 12.0, 6), "z2.mass": xr.DataArray([0.6, 0.85, 1.1], dims="case")}


def _assert_same(lazy, eager):
    assert any(hasattr(lazy[v].data, "dask") for v in lazy.data_vars)
    xr.testing.assert_identical(lazy.compute(), eager)


def test_chunks_threaded_scheduler_equals_in_memory():
    eager = study("all", F, vary=VARY)
    _assert_same(study("all", F, vary=VARY, chunks={"tool_mass": 2, "frequency": 5}), eager)
    _assert_same(study("all", F, vary=VARY, chunks=4), eager)


def test_missing_parameter_nan_chunked():
    eager = study("all", F, vary={"z4.mass": [0.03, 0.05]})
    _assert_same(study("all", F, vary={"z4.mass": [0.03, 0.05]}, chunks={"z4.mass": 1, "frequency": 4}), eager)
    assert np.isnan(eager.total.sel(variant="iso10068-z")).all()


def test_dask_backed_input_runs_lazily():
    import dask.array as da

    tm = xr.DataArray(da.from_array(np.linspace(1.0, 12.0, 6), chunks=2), dims="tool_mass")
    lazy = study("dong2007-v2", F, vary={"tool_mass": tm})
    eager = study("dong2007-v2", F, vary={"tool_mass": xr.DataArray(np.linspace(1.0, 12.0, 6), dims="tool_mass")})
    _assert_same(lazy, eager)


def test_bad_chunks():
    with pytest.raises(HarmonicError, match="chunks: unknown dim 'samples'"):
        study("iso10068-z", F, chunks={"samples": 2})
    with pytest.raises(HarmonicError, match="chunks: size for 'frequency' must be a positive int"):
        study("iso10068-z", F, chunks={"frequency": 0})


def test_local_cluster_processes_equals_in_memory():
    distributed = pytest.importorskip("distributed")
    eager_grid = study("all", F, vary=VARY, window=300.0)
    eager_mc = montecarlo("all", [16.0, 30.0, 60.0, 90.0], samples=64, seed=5)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        grid = study("all", F, vary=VARY, window=300.0, chunks={"tool_mass": 2, "frequency": 6})
        mc = montecarlo("all", [16.0, 30.0, 60.0, 90.0], samples=64, seed=5, chunks={"sample": 16})
        grid_c, mc_c = client.compute([grid, mc], sync=True)
        assert len(client.scheduler_info()["workers"]) == 2
    # Workers run BLAS single-threaded (dask sets OMP_NUM_THREADS=1): the window kernel's matmul may round
    # differently in the last bits, so values are compared to 1e-12; structure and metadata exactly.
    for got, ref in ((grid_c, eager_grid), (mc_c, eager_mc)):
        xr.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)
        assert got.attrs == ref.attrs and list(got.coords) == list(ref.coords)
        for name in got.variables:
            assert got[name].attrs == ref[name].attrs


def test_cli_on_local_cluster_equals_in_memory(tmp_path):
    pytest.importorskip("distributed")
    from harmonic import io
    from harmonic.cli.study import main

    out = tmp_path / "mc.nc"
    assert main(["--variants", "iso10068-z,dong2007-v2", "--monte-carlo", "30", "--seed", "4", "--workers", "2",
                 "--chunk", "8", "--out", str(out), "--quiet"]) == 0
    ref = montecarlo("iso10068-z,dong2007-v2", [16.0, 30.0, 60.0, 90.0], samples=30, seed=4)
    back = io.read(out)
    for var in ("inertia", "loss", "elasticity", "total", "share", "displacement", "factor"):
        np.testing.assert_array_equal(back[var].values, ref[var].values)
