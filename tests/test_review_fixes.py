"""Regression tests for the review's defects: one-line errors instead of tracebacks, nothing half written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import harmonic
from harmonic import HarmonicError, io
from harmonic.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _one_error_line(stderr: str, *needles):
    """``stderr`` is exactly one ``harmonic: error:`` line containing every needle; return it."""
    err = stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("harmonic: error: "), err
    for needle in needles:
        assert needle in err[0], err
    return err[0]


# ----------------------------------------------------------------------------- 1. compare with nothing to compare

@pytest.mark.parametrize("extra", [[], ["--json"]])
@pytest.mark.parametrize("argv, ref", [
    (["--variants", "iso10068-z"], "iso10068-z"),
    (["--variants", "dong2007-v2", "--reference", "dong2007-v2"], "dong2007-v2"),
])
def test_compare_only_the_reference_is_a_one_line_error(argv, ref, extra, capsys):
    assert main(["compare", *argv, "--frequencies", "16", *extra]) == 2
    _one_error_line(capsys.readouterr().err,
                    f"compare: nothing to compare: give at least one variant other than the reference {ref!r}")


def test_compare_text_raises_without_a_variant_besides_the_reference():
    from harmonic.cli.compare import compare_text

    c = harmonic.compare(harmonic.sweep("iso10068-z", [16.0]))
    with pytest.raises(HarmonicError, match="nothing to compare"):
        compare_text(c)


def test_compare_with_one_other_variant_still_prints_the_tables(capsys):
    assert main(["compare", "--variants", "iso10068-z,dong2007-v2", "--frequencies", "16"]) == 0
    out = capsys.readouterr().out
    assert "Relative error |IG - 100| (Table 5)" in out and "dong2007-v2" in out


# ----------------------------------------------------------------------------- 2. plot of study / degenerate files

@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("study") / "st.nc"
    io.write(harmonic.study("dong2007-v2", [16.0, 30.0], vary={"tool_mass": [1.0, 2.0, 3.0]}), path)
    return path


def test_plot_of_a_study_file_with_a_bad_select_names_the_dims_and_creates_nothing(study_file, capsys):
    # a study file is drawn at one value of its extra dims (tests/test_plot_every_file.py); a wrong --select is
    # one line naming the dims, and nothing is created
    assert main(["plot", str(study_file), "--select", "mass=2"]) == 2
    _one_error_line(capsys.readouterr().err, "--select: expected DIM=VALUE with DIM one of")
    assert not study_file.with_name("st-figures").exists()
    out = study_file.parent / "figs"
    assert main(["plot", str(study_file), "--out", str(out), "--select", "tool_mass=99"]) == 2
    assert not out.exists()


def test_figures_of_sweep_refuses_extra_dims_before_writing(study_file, tmp_path):
    from harmonic.plot import figures_of_sweep

    with pytest.raises(HarmonicError, match=r"extra dims \(tool_mass\)"):
        figures_of_sweep(io.read(study_file), tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_plot_of_a_sweep_with_zero_total_is_a_one_line_error(tmp_path, capsys):
    ds = harmonic.sweep("iso10068-z,dong2007-v2", [10.0], window=1e-300)
    assert not (ds.total.values > 0).any()          # the degenerate case of the review
    path = io.write(ds, tmp_path / "tiny.nc")
    assert main(["plot", str(path)]) == 2
    _one_error_line(capsys.readouterr().err, "the total power is zero or NaN everywhere")
    assert not (tmp_path / "tiny-figures").exists()


def test_a_failing_figure_leaves_no_partial_figures(tmp_path, monkeypatch):
    from harmonic.plot import sweep as plot

    def boom(*a, **k):
        raise RuntimeError("drawing failed")

    monkeypatch.setattr(plot, "plot_shares", boom)      # fails on the last figure
    with pytest.raises(RuntimeError):
        plot.figures_of_sweep(harmonic.sweep("iso10068-z", [16.0, 30.0]), tmp_path)
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- 3. harmonic study errors

@pytest.mark.parametrize("argv, message", [
    (["--vary", "z9.mass=1:2:3"], "vary: unknown parameter 'z9.mass'"),
    (["--bogus"], "unrecognized arguments: --bogus (see 'harmonic study --help')"),
    (["--cv", "abc"], "argument --cv: invalid float value: 'abc'"),
    (["--vary", "tool_mass=1:2:3", "--vary", "tool_mass=4,5"], "parameter 'tool_mass' given twice"),
    (["--tool-mass", "nan"], "tool_mass must be >= 0 and finite, got nan"),
    (["--force", "-1"], "argument --force: must be > 0 and finite, got '-1'"),
    (["--window", "0"], "window must be > 0 and finite, got 0.0"),
    (["--monte-carlo", "0"], "--monte-carlo: samples must be a positive integer, got 0"),
    (["--monte-carlo", "3", "--cv", "-0.1"], "--cv must be >= 0 and finite, got -0.1"),
    (["--monte-carlo", "3", "--distribution", "cauchy"], "--distribution must be one of lognormal"),
    (["--monte-carlo", "3", "--seed", "-1"], "--seed must be >= 0, got -1"),
    (["--frequencies", "0"], "frequency must be finite and > 0 Hz, got 0.0"),
    (["--out", "x.csv"], "unknown file suffix '.csv'"),
    (["--variants", "dong2007-v2", "--vary", "ground-z1.k=0,1e4"], "'ground-z1.k' = 0.0 leaves points"),
])
def test_study_errors_are_one_line_without_a_progress_bar(argv, message, capsys):
    assert main(["study", *argv]) == 2
    line = _one_error_line(capsys.readouterr().err, message)
    assert "iso10068-z.toml" not in line and "%|" not in line


def test_readme_study_error_example_prints_exactly_one_line():
    r = subprocess.run([sys.executable, "-m", "harmonic.cli", "study", "--vary", "z9.mass=1:2:3"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("harmonic: error: vary: unknown parameter 'z9.mass'"), lines


def test_study_progress_bar_stays_off_a_terminal_and_for_short_work(capsys):
    """The bar is for a terminal and for work over about 2 s (issue 14 item 10); captured output is neither."""
    assert main(["study", "--variants", "iso10068-z", "--frequencies", "16", "--vary", "tool_mass=2,6"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and "dims: variant=1, tool_mass=2, frequency=1, point=3" in captured.out


# ----------------------------------------------------------------------------- 5. io.write of non-sweeps

def test_csv_of_a_study_is_a_one_line_error_and_writes_nothing(tmp_path):
    ds = harmonic.study("iso10068-z", [16.0], vary={"tool_mass": [2.0, 6.0]})
    with pytest.raises(HarmonicError) as e:
        io.write(ds, tmp_path / "x.csv")
    assert str(e.value) == ("CSV is written for sweeps, responses and respond results only; this Dataset has "
                            "extra dims (tool_mass): write .nc")
    assert list(tmp_path.iterdir()) == []
    xr.testing.assert_identical(io.read(io.write(ds, tmp_path / "x.nc")), ds)


@pytest.mark.parametrize("suffix", [".nc", ".csv"])
def test_write_of_a_dataarray_is_a_harmonic_error(tmp_path, suffix):
    with pytest.raises(HarmonicError, match="^write takes an xarray.Dataset, got DataArray$"):
        io.write(harmonic.sweep("iso10068-z", [16.0]).total, tmp_path / f"x{suffix}")
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- 6. floating points in a study

def test_study_refuses_a_stiffness_that_leaves_the_arm_floating():
    with pytest.raises(HarmonicError, match=r"^vary: 'ground-z1.k' = 0.0 leaves points z1, z2, z3, z4 of "
                                            r"'dong2007-v2' not tied to ground through springs \(k > 0\)"):
        harmonic.study("dong2007-v2", [16.0], vary={"ground-z1.k": [0.0]})


def test_study_names_the_combination_that_floats_a_point():
    # z4 hangs on z2-z4 and z3-z4: either one may be 0, not both at once (outer grid)
    with pytest.raises(HarmonicError, match=r"'z2-z4.k' = 0.0 with 'z3-z4.k' = 0.0 leaves points z4 of"):
        harmonic.study("dong2007-v1", [16.0], vary={"z2-z4.k": [0.0, 1e4], "z3-z4.k": [0.0, 1e4]})
    zipped = {"z2-z4.k": xr.DataArray([0.0, 1e4], dims="case"), "z3-z4.k": xr.DataArray([1e4, 0.0], dims="case")}
    ds = harmonic.study("dong2007-v1", [16.0], vary=zipped)        # never both zero together: fine
    assert np.isfinite(ds.total.values).all() and (ds.total.values > 0).all()


def test_study_allows_k_zero_when_the_point_stays_grounded():
    ds = harmonic.study("dong2007-v2", [16.0], vary={"z2-z4.k": [0.0, 2e4]})
    assert np.isfinite(ds.total.values).all()
    base = harmonic.load("dong2007-v2").with_parameters(**{"z2-z4.k": 0.0})
    np.testing.assert_allclose(ds.total.isel(**{"z2-z4.k": 0}).values.ravel(),
                               harmonic.sweep(base, [16.0]).total.values.ravel(), rtol=1e-12)


def test_check_vary_skips_variants_without_the_parameter():
    from harmonic.study import check_vary
    from harmonic.sweep import resolve_variants

    # iso10068-z has no z2-z4 element: the zero concerns only the Dong model (which stays grounded)
    axes, per_model, missing = check_vary(resolve_variants("iso10068-z,dong2007-v2"), {"z2-z4.k": [0.0]})
    assert list(axes) == ["z2-z4.k"] and list(missing) == ["iso10068-z:z2-z4.k"]
    assert per_model[0] == {} and list(per_model[1]) == ["z2-z4.k"]


# ----------------------------------------------------------------------------- 4. harmonic bench / validate --out

def _stub_benchmark(monkeypatch):
    """Replace the sections of validation.benchmark.main and the machine probe by stubs (the tests time nothing)."""
    import types

    from validation import benchmark as b

    section = types.ModuleType("validation._stub_section")
    section.run = lambda *, quick: {"quick": quick}
    section.render = lambda result: f"## Stub section\n\nquick: {result['quick']}\n"
    monkeypatch.setitem(sys.modules, section.__name__, section)
    monkeypatch.setattr(b, "SECTIONS", [section.__name__])
    monkeypatch.setattr(b, "machine", lambda: {})
    return b


def test_bench_quick_without_out_writes_nothing(monkeypatch, capsys):
    pytest.importorskip("control")          # the benchmark's python-control item (extra "bench")
    b = _stub_benchmark(monkeypatch)

    def refuse(*a, **k):
        raise AssertionError("write_report called by a --quick run without --out")

    monkeypatch.setattr(b, "write_report", refuse)
    before = b.DEFAULT_OUT.read_bytes() if b.DEFAULT_OUT.exists() else None
    assert b.main(["--quick"]) == 0
    out = capsys.readouterr().out
    last = out.rstrip().splitlines()[-1]
    assert last == "harmonic bench: quick run, no report written (give --out FILE to write one)"
    assert (b.DEFAULT_OUT.read_bytes() if b.DEFAULT_OUT.exists() else None) == before
    assert "writes nothing" in b._parser().format_help()


def test_bench_quick_with_out_writes_there(monkeypatch, tmp_path, capsys):
    pytest.importorskip("control")          # the benchmark's python-control item (extra "bench")
    b = _stub_benchmark(monkeypatch)
    target = tmp_path / "perf.md"
    assert b.main(["--quick", "--out", str(target)]) == 0
    assert target.read_text().startswith("# Performance\n") and "## Stub section\n\nquick: True\n" in target.read_text()
    assert capsys.readouterr().out.rstrip().endswith(f"harmonic bench: wrote {target}")


@pytest.mark.parametrize("argv, message", [
    (["--out", "/dev/null/perf.md"], "--out: cannot write '/dev/null/perf.md': '/dev/null' is not a writable"),
    (["--out", "/"], "--out: '/' is a directory, give a file name"),
    (["--bogus"], "unrecognized arguments: --bogus (see 'harmonic bench --help')"),
    (["--repeats", "x"], "argument --repeats: invalid int value: 'x'"),
    (["--repeats", "0"], "--repeats must be >= 1, got 0"),
])
def test_bench_errors_are_one_line_before_any_timing(argv, message, monkeypatch, capsys):
    from validation import benchmark as b

    def refuse(*a, **k):
        raise AssertionError("the timing started")

    monkeypatch.setattr(b, "run_sections", refuse)
    monkeypatch.setattr(b, "machine", refuse)
    assert main(["bench", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    _one_error_line(captured.err, message)


def test_bench_write_report_is_atomic(monkeypatch, tmp_path):
    from validation import benchmark as b

    report = tmp_path / "performance.md"
    b.write_report("# Performance\n\nold\n", report)
    before = report.read_text()

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(b.os, "replace", fail)
    with pytest.raises(OSError):
        b.write_report("# Performance\n\nnew\n", report)
    assert report.read_text() == before and sorted(p.name for p in tmp_path.iterdir()) == ["performance.md"]


def test_validate_checks_out_before_the_simulations(monkeypatch, capsys):
    from validation import crosscheck

    def refuse(*a, **k):
        raise AssertionError("the simulations started")

    monkeypatch.setattr(crosscheck, "crosscheck", refuse)
    assert main(["validate", "--quick", "--out", "/dev/null/v"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["harmonic: error: --out: cannot write '/dev/null/v': '/dev/null' is not a writable "
                   "directory"]
