"""The command line, in process: every command, the delegates, and one-line errors with exit status 2."""

import argparse
import json
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import harmonic
from harmonic import io
from harmonic.cli import DELEGATES, main

ROOT = Path(__file__).resolve().parents[1]

GOOD_MODEL = """
name = "two masses"
drive = "b"
[points.a]
label = "A"
mass = 1.0
[points.b]
label = "B"
mass = 0.5
[[elements]]
between = ["ground", "a"]
k = 1000
c = 5
[[elements]]
between = ["a", "b"]
k = 2000
c = 3
"""


@pytest.fixture
def cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_models_lists_the_catalog(capsys):
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    for name in harmonic.names():
        assert name in out
    assert "Table 2" in out and "source:" in out


def test_sweep_default_is_the_papers_study(cwd, capsys):
    assert main(["sweep"]) == 0
    out = capsys.readouterr().out
    ds = io.read(cwd / "sweep.nc")
    assert list(ds.variant.values) == list(harmonic.PAPER)
    f = ds.frequency.values
    assert f.size == 1000 and f[0] == 1.0 and f[-1] == pytest.approx(1000.0)
    np.testing.assert_allclose(np.diff(np.log(f)), np.log(1000) / 999)
    assert ds.attrs["force_amplitude"] == 200.0 and ds.attrs["tool_mass"] == 6.0
    assert ds.attrs["measure"] == "steady"
    # summary: the peak of each variant and where the file went
    i = int(np.argmax(ds.total.sel(variant="iso10068-z").values))
    assert f"{ds.total.sel(variant='iso10068-z').values[i]:.4g}" in out
    assert "wrote sweep.nc" in out


def test_sweep_options_and_csv(cwd, capsys):
    (cwd / "two.toml").write_text(GOOD_MODEL)
    args = ["sweep", "--variants", "iso10068-z,two.toml", "--frequencies", "16", "30", "--window", "300",
            "--force", "100", "--tool-mass", "3", "--out", "res.csv"]
    assert main(args) == 0
    assert "wrote res.csv (CSV" in capsys.readouterr().out
    lines = (cwd / "res.csv").read_text().splitlines()
    assert lines[0] == ",".join(harmonic.io.CSV_COLUMNS)
    assert len(lines) == 1 + 2 * ((3 + 2) * 4 + 2)
    head = "sweep,two,3.0,sine force 100 N peak,window 300 s,"
    assert any(line.startswith(head + "16.0,loss,2,B,") for line in lines)
    ref = harmonic.sweep(["iso10068-z", "two.toml"], [16, 30], force=100, tool_mass=3, window=300.0)
    row = next(line for line in lines if line.startswith(head + "30.0,elasticity,1,A,")).split(",")
    assert float(row[12]) == float(ref.elasticity.sel(variant="two", frequency=30.0, point=1))


def test_sweep_linear_range(cwd):
    assert main(["sweep", "--fmin", "10", "--fmax", "100", "--points", "10", "--linear", "--out", "lin.nc"]) == 0
    np.testing.assert_allclose(io.read(cwd / "lin.nc").frequency.values, np.linspace(10, 100, 10))
    assert main(["sweep", "--fmin", "10", "--fmax", "1000", "--points", "3", "--log", "--out", "log.nc"]) == 0
    np.testing.assert_allclose(io.read(cwd / "log.nc").frequency.values, [10, 100, 1000])


def test_compare_tables(capsys):
    assert main(["compare", "--window", "300"]) == 0
    out = capsys.readouterr().out
    assert "Relative error |IG - 100| (Table 5)" in out
    table5 = out.split("(Table 5)")[1].split("\n\n")[0]
    line = next(li for li in table5.splitlines() if li.startswith("dong2007-v2"))
    assert line.split()[1:] == ["2.1", "46.8", "13.7", "2.2"]
    assert "hand-tool" in out and "IP: power of each kind" in out


def test_compare_json(capsys):
    assert main(["compare", "--window", "300", "--frequencies", "16", "90", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["reference"] == "iso10068-z" and data["measure"] == "window" and data["window_s"] == 300.0
    assert data["frequency_Hz"] == [16.0, 90.0]
    v2 = data["variants"]["dong2007-v2"]
    c = harmonic.compare(harmonic.sweep("all", [16, 90], window=300.0))
    np.testing.assert_allclose(v2["relative_error"], c.relative_error.sel(variant="dong2007-v2").values, atol=1e-6)
    assert set(v2["ip"]) == {"inertia", "loss", "elasticity"}
    assert set(v2["segment_share"]) == {"shoulder-arm", "elbow-forearm-wrist", "hand-tool"}


def test_plot_writes_figures(cwd, capsys):
    io.write(harmonic.sweep(["iso10068-z", "dong2007-v1"], np.geomspace(1, 1000, 20)), cwd / "s.nc")
    assert main(["plot", "s.nc", "--out", "figs"]) == 0
    names = sorted(p.name for p in (cwd / "figs").iterdir())
    assert names == ["elasticity.png", "inertia.png", "loss.png", "shares.png", "total.png"]
    assert "wrote 5 figures" in capsys.readouterr().out
    assert main(["plot", "s.nc"]) == 0  # default: next to the file
    assert (cwd / "s-figures" / "total.png").stat().st_size > 0


def test_reproduce_passes_out(cwd, monkeypatch, capsys):
    import harmonic.reports.paper

    seen = {}

    def fake(out, progress=None):
        seen["out"] = out
        progress("step")
        return Path(out) / "paper-reproduction.md"

    monkeypatch.setattr(harmonic.reports.paper, "reproduce", fake)
    assert main(["reproduce", "--out", "rep"]) == 0
    assert seen["out"] == "rep"
    assert "wrote rep/paper-reproduction.md" in capsys.readouterr().out


def _fake_delegate(monkeypatch, module_name, seen):
    def fake_main(argv):
        seen.append(argv)
        p = argparse.ArgumentParser(prog=f"fake {module_name}")
        p.add_argument("--level", default="x")
        p.parse_args(argv)
        return 0

    module = types.ModuleType(module_name)
    module.main = fake_main
    monkeypatch.setitem(sys.modules, module_name, module)


@pytest.mark.parametrize("command", sorted(DELEGATES))
def test_delegates_pass_argv_through_unchanged(command, monkeypatch, capsys):
    seen = []
    _fake_delegate(monkeypatch, DELEGATES[command][0], seen)
    assert main([command, "--level", "quick"]) == 0
    assert seen == [["--level", "quick"]]
    assert main([command, "--help"]) == 0
    assert f"fake {DELEGATES[command][0]}" in capsys.readouterr().out
    assert seen[-1] == ["--help"]


@pytest.mark.parametrize("command", sorted(DELEGATES))
def test_missing_delegate_is_one_line_error(command, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, DELEGATES[command][0], None)
    assert main([command, "--help"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("harmonic: error:") and DELEGATES[command][0] in err


def test_top_level_help_lists_every_command(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for command in ("models", "sweep", "compare", "plot", "reproduce", *DELEGATES):
        assert f"    {command}" in out


@pytest.mark.parametrize("command", ["models", "sweep", "compare", "plot", "reproduce"])
def test_every_command_has_help_with_examples(command, capsys):
    assert main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert "example" in out and f"harmonic {command}" in out


def test_help_in_a_subprocess_loads_nothing_heavy():
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    run = subprocess.run([sys.executable, "-m", "harmonic.cli", "--help"], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=60)
    assert run.returncode == 0, run.stderr
    assert "commands:" in run.stdout and "reproduce" in run.stdout
    code = ("import sys, harmonic.cli; heavy = [m for m in ('matplotlib', 'scipy.integrate', 'dask') "
            "if m in sys.modules]; print(heavy)")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT,
                         timeout=60)
    assert run.stdout.strip() == "[]", run.stderr


BAD_MODEL = 'name = "broken"\ndrive = "z1"\n[points.z1]\nlabel = "x"\nmass = -1.0\n'

ERRORS = [
    (["sweep", "--variants", "nope"], "unknown variant 'nope'"),
    (["sweep", "--force", "abc"], "argument --force: must be a number"),
    (["sweep", "--force", "-1"], "argument --force: must be > 0"),
    (["sweep", "--tool-mass", "inf"], "argument --tool-mass: must be >= 0"),
    (["sweep", "--window", "nan"], "argument --window: must be > 0"),
    (["sweep", "--frequencies", "0"], "argument --frequencies: must be > 0"),
    (["sweep", "--frequencies", "16", "x"], "argument --frequencies: must be a number"),
    (["sweep", "--fmin", "0"], "argument --fmin: must be > 0"),
    (["sweep", "--fmin", "100", "--fmax", "10"], "--fmin must be below --fmax"),
    (["sweep", "--points", "1"], "argument --points: must be >= 2"),
    (["sweep", "--points", "2.5"], "argument --points: must be a whole number"),
    (["sweep", "--frequencies", "16", "--fmin", "1"], "either --frequencies or --fmin"),
    (["sweep", "--variants", "bad.toml"], "points.z1.mass must be > 0"),
    (["sweep", "--variants", "missing.toml"], "'missing.toml' not found"),
    (["sweep", "--out", "no/such/dir/s.nc"], "does not exist"),
    (["sweep", "--out", "s.xlsx"], "unknown file suffix '.xlsx'"),
    (["sweep", "--bogus"], "unrecognized arguments: --bogus"),
    (["compare", "--reference", "nope"], "unknown variant 'nope'"),
    (["compare", "--variants", "all,iso10068-z"], "given twice"),
    (["plot", "missing.nc"], "'missing.nc' not found"),
    (["plot", "bad.toml"], "only read NetCDF"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
]


@pytest.mark.parametrize("argv, message", ERRORS, ids=[" ".join(a) for a, _ in ERRORS])
def test_user_mistakes_exit_2_with_one_line(argv, message, cwd, capsys):
    (cwd / "bad.toml").write_text(BAD_MODEL)
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1, captured.err
    assert captured.err.startswith("harmonic: error: ")
    assert message in captured.err
    assert "Traceback" not in captured.err
    assert sorted(p.name for p in cwd.iterdir()) == ["bad.toml"]  # no output, no partial file


def test_unwritable_output_after_compute_leaves_nothing(cwd, monkeypatch, capsys):
    def fail(ds, path, **kwargs):
        raise OSError(13, "Permission denied", str(path))

    monkeypatch.setattr(io, "write", fail)
    monkeypatch.setattr(io, "write_arrays", fail)       # the default sweep writes plain arrays
    assert main(["sweep", "--frequencies", "16", "--out", "s.nc"]) == 2
    err = capsys.readouterr().err
    assert err == "harmonic: error: cannot access 's.nc': Permission denied\n"
    assert list(cwd.iterdir()) == []


def test_netcdf_from_cli_opens_with_plain_xarray(cwd):
    assert main(["sweep", "--frequencies", "16", "90", "--window", "300"]) == 0
    with xr.open_dataset(cwd / "sweep.nc") as raw:
        assert raw.attrs["window"] == 300.0 and "complex" in raw.dims


def test_a_closed_pipe_on_stdout_stops_quietly(tmp_path):
    """``harmonic models | head -1``: no 'Broken pipe' error line, the status of a writer stopped by SIGPIPE (141)."""
    import subprocess
    import sys

    code = ("import sys, os; r, w = os.pipe(); os.close(r); os.dup2(w, 1)\n"
            "from harmonic.cli import main\nsys.exit(main(['impedance']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 141 and "error" not in done.stderr, (done.returncode, done.stderr)
