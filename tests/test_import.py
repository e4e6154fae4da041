"""Start-up stays light: which modules ``import harmonic``, ``harmonic --help`` and a small sweep load.

Each check runs in a fresh interpreter and asserts the modules, not the time
(the times are measured by ``harmonic bench``, ``validation/bench/start.py``).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("matplotlib", "scipy.integrate", "dask", "distributed", "numba", "polars")
DATA = ("xarray", "pandas")


def loaded_after(statement: str, watch: tuple[str, ...] = HEAVY) -> list[str]:
    """The modules of ``watch`` (or their submodules) in sys.modules after running ``statement`` in a new interpreter."""
    code = (f"import json, sys\n{statement}\n"
            f"print(json.dumps(sorted(m for m in sys.modules if any(m == h or m.startswith(h + '.') for h in {watch!r}))))")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_import_harmonic_loads_no_heavy_modules_nor_xarray():
    assert loaded_after("import harmonic", HEAVY + DATA) == []


def test_a_public_name_loads_its_module_on_first_access():
    assert loaded_after("import harmonic; harmonic.load('iso10068-z'); harmonic.Model", DATA) == []
    assert loaded_after("import harmonic; harmonic.sweep") == []
    assert loaded_after("import harmonic; harmonic.sweep; harmonic.io", DATA) == []     # xarray: when a Dataset is made
    assert "xarray" in loaded_after("import harmonic; harmonic.sweep('iso10068-z', [16.0])", DATA)


def test_the_kernels_load_no_heavy_modules():
    assert loaded_after("import harmonic.engine.steady, harmonic.engine.products, harmonic.engine.elimination, "
                        "harmonic.engine.window", HEAVY + DATA) == []


def test_checking_for_the_compiled_kernel_does_not_import_numba():
    assert loaded_after("from harmonic.engine import compiled; compiled.available()") == []


def test_help_loads_no_heavy_modules_nor_xarray():
    statement = "from harmonic.cli import main\nassert main(['--help']) == 0"
    assert loaded_after(statement, HEAVY + DATA) == []
    done = subprocess.run([sys.executable, "-m", "harmonic.cli", "--help"], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "usage" in done.stdout.lower()


def _small_sweep(tmp_path, *extra: str) -> str:
    out = tmp_path / "sweep.nc"
    return (f"from harmonic.cli import main\n"
            f"assert main(['sweep', '--variants', 'all', *{list(extra)!r}, '--out', {str(out)!r}]) == 0\n"
            f"import os\nassert os.path.getsize({str(out)!r}) > 0")


@pytest.mark.parametrize("extra", [(), ("--acceleration", "10rms")], ids=["arrays", "dataset"])
def test_a_small_sweep_written_to_netcdf_loads_no_dask_matplotlib_or_scipy_integrate(tmp_path, extra):
    """xarray imports dask (and distributed) to build and write a Dataset unless harmonic._xarray wraps its checks
    (the Dataset path: a prescribed acceleration)."""
    assert loaded_after(_small_sweep(tmp_path, *extra),
                        ("dask", "distributed", "matplotlib", "scipy.integrate", "polars")) == []


def test_the_default_sweep_command_loads_neither_xarray_nor_pandas(tmp_path):
    """``harmonic sweep`` to .nc computes and writes plain arrays (harmonic.sweep.sweep_arrays, harmonic.io.write_arrays)."""
    out = tmp_path / "sweep.nc"
    statement = f"from harmonic.cli import main\nassert main(['sweep', '--variants', 'all', '--out', {str(out)!r}]) == 0"
    assert loaded_after(statement, HEAVY + DATA + ("scipy",)) == []
    assert out.stat().st_size > 0


def test_a_small_sweep_loads_no_numba(tmp_path):
    assert loaded_after(_small_sweep(tmp_path), ("numba",)) == []


def test_dask_backed_data_still_work_after_the_lazy_checks(tmp_path):
    """Once dask is imported, xarray's own checks answer again: chunked data stay lazy and write correctly."""
    pytest.importorskip("dask")
    out = tmp_path / "lazy.nc"
    statement = (
        "import numpy as np\nfrom harmonic._xarray import xr\n"
        "assert xr.DataArray(np.ones(4)).chunks is None\n"
        "import dask.array as da\n"
        "a = xr.DataArray(da.arange(4.0, chunks=2), dims='x')\n"
        "assert a.chunks == ((2, 2),) and float((2 * a).sum().compute()) == 12.0\n"
        f"xr.Dataset({{'a': a}}).to_netcdf({str(out)!r}, engine='h5netcdf')\n"
        f"assert xr.open_dataset({str(out)!r}, engine='h5netcdf').a.values.tolist() == [0.0, 1.0, 2.0, 3.0]")
    assert "dask.array" in loaded_after(statement, ("dask",))


def test_public_submodules_are_attributes_and_callable_modules_stay_callable():
    statement = (
        "import types, harmonic\n"
        "for name in ('io', 'plot', 'engine', 'catalog', 'model', 'cli'):\n"
        "    assert isinstance(getattr(harmonic, name), types.ModuleType), name\n"
        "import harmonic.sweep, harmonic.study, harmonic.compare, harmonic.montecarlo, harmonic.sensitivity\n"
        "for name in ('sweep', 'study', 'compare', 'montecarlo', 'sensitivity'):\n"
        "    assert getattr(harmonic, name) is sys.modules['harmonic.' + name] and callable(getattr(harmonic, name))\n"
        "assert {'io', 'plot', 'sweep', 'HarmonicError', '__version__'} <= set(dir(harmonic))\n"
        "assert set(harmonic.__all__) <= set(dir(harmonic))\n"
        "try:\n    harmonic.no_such_name\nexcept AttributeError as e:\n    assert 'no_such_name' in str(e)\n"
        "else:\n    raise AssertionError('no AttributeError')")
    assert loaded_after(statement) == []

