"""Requests sized before anything is allocated, against the memory the process may really use (issue 21.5).

Each refusal must come from the shapes alone: the tests give the process little
memory (``limits.available_memory`` replaced) or ask for absurd counts, and a
refusal that allocated first would run out of memory or time instead.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import harmonic
from harmonic import limits
from harmonic.cli import main
from harmonic.errors import HarmonicError
from harmonic.sweep import check_size, sweep_bytes
from test_hostile import _chain          # the same n-point chain as the hostile-model tests


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("harmonic: error: "), lines
    return lines[0]


@pytest.mark.parametrize("points", ["1000000000", "30000000"])
def test_responses_is_sized_before_the_grid_is_made(capsys, points):
    assert "needs" in _error(capsys, ["responses", "--points", points])


def test_library_responses_is_sized(monkeypatch):
    monkeypatch.setattr(limits, "available_memory", lambda: 10**6)
    with pytest.raises(HarmonicError, match=r"the responses \(5 variants x 2000 frequencies x 4 points\) needs"):
        harmonic.responses("all", np.geomspace(1, 1000, 2000))


def test_study_vary_is_sized_before_its_values_are_made(capsys):
    assert "--vary tool_mass with 1000000000 values needs" in _error(
        capsys, ["study", "--vary", "tool_mass=1:12:1000000000", "--frequencies", "16"])


@pytest.mark.parametrize("spec, word", [("peak=500,rate=30,width=4ms,harmonics=10000000", "harmonics=10000000"),
                                        ("peak=500,rate=20:60:100000000,width=4ms", "COUNT 100000000"),
                                        ("peak=500,rate=20:60:1500,width=4ms,harmonics=1000", "harmonic lines")])
def test_respond_pulses_are_sized_before_any_work(capsys, spec, word):
    assert word in _error(capsys, ["respond", "--pulses", spec])


def test_respond_refuses_a_file_of_too_many_excitations_or_bands(capsys, tmp_path):
    toml = tmp_path / "rates.toml"
    toml.write_text("".join(f'[[excitation]]\nkind = "sine"\nfrequency = {20 + i}\namplitude = 1\n'
                            for i in range(2001)))
    assert "2001 excitations" in _error(capsys, ["respond", "--excitation", str(toml)])
    bands = tmp_path / "bands.csv"
    bands.write_text("f_lo,f_hi,psd\n" + "".join(f"{10 + i},{11 + i},1\n" for i in range(10_001)))
    assert "10001 bands" in _error(capsys, ["respond", "--random", str(bands)])
    bands.write_text("f_lo,f_hi,psd\n" + "1," * 1_200_000 + "\n")
    assert "over the" in _error(capsys, ["respond", "--random", str(bands)])


def test_the_window_estimate_covers_the_measured_peak():
    """Measured: a 100-point chain, 20 frequencies, T = 300 s peaks at 4.85 GB (the old estimate: 2 MB)."""
    assert sweep_bytes(1, 20, 100, window=300.0) > 4.85e9
    assert sweep_bytes(1, 20, 100, window=300.0) < 3 * 4.85e9          # honest, not a blanket refusal
    assert sweep_bytes(1, 20, 100) < 1e6                                # the steady state needs no such work


def test_a_large_chain_over_a_window_is_refused_before_it_runs(monkeypatch):
    monkeypatch.setattr(limits, "available_memory", lambda: 4 * 10**9)
    with pytest.raises(HarmonicError, match=r"needs 5\.6[0-9] GB"):
        check_size([_chain(100)], 20, window=300.0)


def test_available_memory_respects_ulimit_v():
    code = ("import resource; resource.setrlimit(resource.RLIMIT_AS, (3 << 30, resource.RLIM_INFINITY)); "
            "from harmonic import limits; print(limits.available_memory())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert 0 < int(out) <= 3 << 30


@pytest.mark.parametrize("version", ["v2", "v1"])
def test_available_memory_respects_the_cgroup_limit(monkeypatch, tmp_path, version):
    proc = tmp_path / "cgroup"
    if version == "v2":
        proc.write_text("0::/job\n")
        d = tmp_path / "job"
        d.mkdir()
        (d / "memory.max").write_text("1000000000\n")
        (d / "memory.current").write_text("400000000\n")
    else:
        proc.write_text("4:memory:/job\n0::/\n")
        d = tmp_path / "memory" / "job"
        d.mkdir(parents=True)
        (d / "memory.limit_in_bytes").write_text("1000000000\n")
        (d / "memory.usage_in_bytes").write_text("400000000\n")
    monkeypatch.setattr(limits, "CGROUP_ROOT", str(tmp_path))
    monkeypatch.setattr(limits, "PROC_CGROUP", str(proc))
    assert limits.available_memory() <= 600_000_000
    (d / ("memory.max" if version == "v2" else "memory.limit_in_bytes")).write_text(
        "max\n" if version == "v2" else "9223372036854771712\n")
    assert limits.available_memory() > 600_000_000 or limits._meminfo() <= 600_000_000


# -- a compression bomb is refused by what the file declares, before any data is read (21.5) ------------------

BOMB = 200_000_000          # float64 values: 1.6 GB declared, a few kB to MB on disk


def _nc_bomb(tmp_path):
    """A harmonic sweep file plus one gzip-compressed variable of 1.6 GB of zeros, small on disk."""
    import h5netcdf

    path = tmp_path / "bomb.nc"
    harmonic.io.write(harmonic.sweep("iso10068-z", [16.0, 30.0]), path)
    with h5netcdf.File(path, "a") as f:
        f.dimensions["big"] = BOMB
        v = f.create_variable("zeros", ("big",), dtype="f8", chunks=(1 << 22,), compression="gzip",
                              fillvalue=0.0)
        v[: 1 << 22] = np.zeros(1 << 22)            # one chunk written (compressed zeros), the rest never
    return path


def test_a_netcdf_bomb_is_refused_by_its_declared_size(tmp_path, monkeypatch):
    path = _nc_bomb(tmp_path)
    assert path.stat().st_size < 2e6
    monkeypatch.setattr(limits, "available_memory", lambda: 10**12)       # the memory would allow it
    with pytest.raises(HarmonicError, match=r"^file '.*bomb\.nc' declares 1\.6 GB of arrays in .* on disk"):
        harmonic.io.read(path)


@pytest.mark.parametrize("command", ["compare", "plot"])
def test_compare_and_plot_refuse_a_bomb_in_one_line(capsys, tmp_path, command):
    path = _nc_bomb(tmp_path)
    argv = [command, str(path)] + (["--out", str(tmp_path / "figs")] if command == "plot" else [])
    line = _error(capsys, argv)
    assert "bomb.nc" in line and "1.6 GB" in line and f"at most {limits.MAX_EXPANSION} times" in line
    assert not (tmp_path / "figs").exists()


@pytest.mark.filterwarnings("ignore::UserWarning")        # zarr: consolidated metadata is not in its v3 spec
def test_a_zarr_bomb_is_refused_by_its_declared_size(tmp_path):
    pytest.importorskip("zarr")
    import dask.array as da
    import xarray as xr

    from harmonic.io.writer import COMPLETE

    store = tmp_path / "bomb.zarr"
    xr.Dataset({"zeros": ("big", da.zeros(BOMB, chunks=1 << 24))}).to_zarr(store, compute=False)  # chunks unwritten
    (store / COMPLETE).write_text("")
    with pytest.raises(HarmonicError, match=r"bomb\.zarr' declares 1\.6 GB of arrays"):
        harmonic.io.read(store)


def test_the_bomb_bound_spares_real_files(tmp_path):
    """A result as harmonic writes it (uncompressed NetCDF) declares about its size on disk: read back whole."""
    path = harmonic.io.write(harmonic.sweep("all", np.geomspace(1, 1000, 200)), tmp_path / "s.nc")
    from harmonic.io.netcdf import declared_bytes

    assert declared_bytes(path) <= 2 * path.stat().st_size
    limits.check_expansion(limits.READ_UNCHECKED * 1.5, limits.READ_UNCHECKED * 1.5 / limits.MAX_EXPANSION,
                           what="at the bound")
    with pytest.raises(HarmonicError, match="at most 100 times"):
        limits.check_expansion(limits.READ_UNCHECKED * 1.5, limits.READ_UNCHECKED * 1.5 / limits.MAX_EXPANSION / 1.01,
                               what="past the bound")
    assert harmonic.io.read(path).sizes["frequency"] == 200
