"""Defects a new user hit (issue 21, items 4 and 5), each refused in one line with exit status 2.

In process through :func:`harmonic.cli.main` (fast); the cases that need a real
process (signals, ``ulimit -f``, a closed stdout) are in ``tests/test_faults.py``.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
import xarray as xr

import harmonic
from harmonic.cli import main
from harmonic.errors import HarmonicError
from harmonic.finite import check_result


def _one_line(capsys, argv, *, where=None):
    """Run ``harmonic argv``: exit 2, exactly one line on stderr (returned), no output file at ``where``."""
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("harmonic: error: "), err
    if where is not None:
        assert not os.path.exists(where)
    return lines[0]


# -- non-finite results are never written or printed (21.5 "Non-finite results written or printed") ---------

@pytest.mark.parametrize("argv, word", [
    (["sweep", "--frequencies", "16", "90", "--acceleration", "1e308"], "overflows double precision"),
    (["sweep", "--frequencies", "16", "90", "--force", "1e200"], "double precision"),
    (["responses", "--frequencies", "16", "--force", "1e200"], "overflows double precision"),
    (["respond", "--sine", "frequency=1e300,amplitude=200"], "nan"),
    (["respond", "--pulses", "peak=1e-320,rate=30,width=4ms"], "nan"),
    (["respond", "--sine", "frequency=1e-320,amplitude=200"], "inf"),
    (["respond", "--tool-mass", "1e308", "--sine", "frequency=30,amplitude=200"], "double precision"),
])
def test_a_result_beyond_double_precision_is_one_line_and_no_file(capsys, tmp_path, argv, word):
    out = tmp_path / ("x.csv" if argv[0] != "sweep" else "x.nc")
    line = _one_line(capsys, [*argv, "--out", str(out)], where=out)
    assert word in line


# -- an amplitude too large is an overflow, named with its flag and limit, not a resonance (21.4) ----------------

@pytest.mark.parametrize("argv, flag", [
    (["sweep", "--frequencies", "16", "90", "--force", "{F}"], "--force"),
    (["sweep", "--frequencies", "16", "90", "--window", "2", "--force", "{F}"], "--force"),
    (["sweep", "--frequencies", "16", "90", "--acceleration", "{F}peak"], "--acceleration"),
    (["responses", "--frequencies", "16", "90", "--force", "{F}"], "--force"),
    (["study", "--frequencies", "16", "90", "--vary", "tool_mass=2,6", "--force", "{F}"], "--force"),
    (["respond", "--sine", "frequency=30,amplitude={F}"], "--sine amplitude"),
    (["respond", "--pulses", "peak={F},rate=30,width=4ms", "--window", "2"], "--pulses peak"),
])
def test_a_huge_amplitude_is_named_an_overflow_with_a_limit_that_holds(capsys, tmp_path, argv, flag):
    """--force 1e200: one line naming the flag, its value, the largest double and a limit; at the limit it runs."""
    import re

    out = tmp_path / ("x.csv" if argv[0] in ("responses", "respond") else "x.nc")
    line = _one_line(capsys, [a.format(F="1e200") for a in argv] + ["--out", str(out)], where=out)
    assert f"{flag} 1e+200 " in line and "overflows double precision" in line and "1.8e+308" in line, line
    assert "not a resonance" in line and "undamped" not in line, line
    limit = float(re.search(r"finite below about (\S+) ", line).group(1))
    assert 1e70 < limit < 1e160
    assert main([a.format(F=repr(limit)) for a in argv] + ["--out", str(out)]) == 0      # the stated limit holds
    assert out.exists()


@pytest.mark.parametrize("command", ["sweep", "responses", "study"])
def test_a_huge_force_on_a_real_undamped_resonance_is_still_the_resonance(capsys, tmp_path, command):
    """Not finite at 1 N either: the error names the resonance, not an overflow."""
    line = _one_line(capsys, [command, "--variants", _undamped_one_mass(tmp_path), "--tool-mass", "0",
                              "--frequencies", "10", "--force", "1e200", "--out", str(tmp_path / "x.nc")],
                     where=tmp_path / "x.nc")
    assert "overflow" not in line and ("undamped" in line or "singular" in line or "not finite" in line), line


def test_impedance_at_subnormal_frequencies_is_one_line(capsys):
    line = _one_line(capsys, ["impedance", "--frequencies", "1e-320", "1e-300"])
    assert "'impedance' is inf" in line


def test_impedance_names_the_frequency_given_not_inf(capsys):
    line = _one_line(capsys, ["impedance", "--frequencies", "1e308"])
    assert "1e+308 Hz" in line and "inf Hz" not in line


@pytest.mark.parametrize("argv", [["sweep", "--tool-mass", "1e308", "--points", "20"],
                                  ["study", "--cv", "1e308", "--monte-carlo", "4", "--frequencies", "16"],
                                  ["study", "--fmax", "inf"]])
def test_warnings_never_add_lines_to_a_one_line_error(capsys, tmp_path, argv):
    _one_line(capsys, [*argv, "--out", str(tmp_path / "x.nc")], where=tmp_path / "x.nc")


def test_library_responses_refuse_an_overflowing_force():
    with pytest.raises(HarmonicError, match="'input_power' is inf"):
        harmonic.responses("iso10068-z", [16.0], force=1e200)


def test_library_at_acceleration_refuses_an_overflow():
    with pytest.raises(HarmonicError, match="is inf"):
        harmonic.sweep("iso10068-z", [16.0, 90.0], acceleration=1e308)


def test_io_write_refuses_a_hand_made_dataset_with_inf(tmp_path):
    ds = harmonic.sweep("iso10068-z", [16.0, 90.0])
    ds["total"][0, 1] = np.inf
    with pytest.raises(HarmonicError, match=r"'total' is inf at variant='iso10068-z', frequency=90 Hz"):
        harmonic.io.write(ds, tmp_path / "x.nc")
    assert list(tmp_path.iterdir()) == []


def test_padding_nan_is_accepted_a_stray_nan_is_not():
    ds = harmonic.sweep("all", [16.0])          # iso10068-z has 3 points, the Dong variants 4: NaN padding
    assert int(np.isnan(ds["inertia"]).sum()) > 0
    check_result(ds)
    bad = ds.copy(deep=True)
    bad["inertia"][1, 0, 0] = np.nan
    with pytest.raises(HarmonicError, match="'inertia' is nan at variant='dong2007-v1'"):
        check_result(bad)


def test_lazy_variables_are_not_computed_by_the_check():
    pytest.importorskip("dask")
    ds = xr.Dataset({"total": ("frequency", [1.0, np.inf])}).chunk()
    check_result(ds)                           # not computed here: the builder of lazy results checks pieces


# -- hostile inputs to harmonic respond: one line, exit 2 (21.5 "Tracebacks in harmonic respond") ------------

def _undamped_one_mass(tmp_path):
    import math

    p = tmp_path / "one.toml"
    p.write_text(f'name = "one"\ndrive = "p1"\n[points.p1]\nlabel = "p"\nmass = 1.0\n'
                 f'[[elements]]\nbetween = ["ground", "p1"]\nk = {(2 * math.pi * 10) ** 2!r}\nc = 0\n')
    return str(p)


@pytest.mark.parametrize("excitation, words", [
    (["--sine", "frequency=10,amplitude=1"], ("no periodic steady state", "10 Hz")),
    (["--pulses", "peak=1,rate=5,width=4ms"], ("no periodic steady state", "10 Hz")),
    (["--random", "{band}"], ("undamped mode at 10 Hz",)),
])
def test_an_undamped_mode_exactly_at_resonance_is_one_line(capsys, tmp_path, excitation, words):
    """No steady state exists (sine, pulses) and the variance is infinite (a band over it): one line naming the mode."""
    band = tmp_path / "band.csv"
    band.write_text("f_lo,f_hi,psd\n5,15,1\n")
    argv = [a.format(band=band) for a in excitation]
    line = _one_line(capsys, ["respond", "--variants", _undamped_one_mass(tmp_path), "--tool-mass", "0", *argv,
                              "--out", str(tmp_path / "x.nc")], where=tmp_path / "x.nc")
    assert "'one'" in line and all(w in line for w in words), line


def test_an_undamped_mode_at_resonance_over_a_window_from_rest_is_exact(capsys, tmp_path):
    """From rest the response at an undamped resonance grows as t sin(wt) (secular term): finite, computed, exit 0."""
    import math

    out = tmp_path / "x.nc"
    assert main(["respond", "--variants", _undamped_one_mass(tmp_path), "--tool-mass", "0", "--sine",
                 "frequency=10,amplitude=1", "--window", "10", "--out", str(out)]) == 0
    ds = harmonic.io.read(out)
    # z = (F0 / (2 m w)) (sin(wt)/w - t cos(wt)) from rest; the input power F z' has mean over [0, T]
    # (1/T) int_0^T F0 sin(wt) F0 t sin(wt) / (2m) dt = F0^2 T / (8 m) (1 + O(1/(wT))) with m = 1 kg, F0 = 1 N.
    w, T = 2 * math.pi * 10, 10.0
    exact = (T ** 2 / 4 - T * math.sin(2 * w * T) / (4 * w) - (math.cos(2 * w * T) - 1) / (8 * w ** 2)) / (2 * T)
    assert float(ds.input_power.squeeze()) == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize("option, content, word", [
    ("--random", b"f_lo,f_hi,psd\n\xff\xfe,1,2\n", "not UTF-8"),
    ("--excitation", b'kind = "sine"\n\xff\n', "not UTF-8"),
    ("--excitation", b"a = " + b"[" * 100_000 + b"]" * 100_000 + b"\n", "nested too deeply"),
    ("--excitation", b'kind = ["pulses"]\n', "kind must be one of"),
    ("--excitation", b'kind = "periodic"\nfundamental = 10\nharmonics = [["a", 1.0]]\n', "k must be a whole number"),
    ("--excitation", b'kind = "periodic"\nfundamental = 10\nharmonics = [[1.7, 1.0, 0.0]]\n', "got '1.7'"),
    ("--excitation", b'kind = "periodic"\nfundamental = 10\nharmonics = [[1, 1.0], [1, 2.0]]\n', "k = 1 given twice"),
    ("--excitation", b'kind = "periodic"\nfundamental = 10\nharmonics = [[1, "x"]]\n', "re and im must be numbers"),
    ("--excitation", b'excitation = [1, 2]\n', "must be a table"),
    ("--random", b"f_lo,f_hi,psd\n" + b"1" * 140_000 + b",2,3\n", "field larger than field limit"),
    ("--random", b"f_lo,f_hi,psd,x\n10,100,2,5\n", "needs the header"),
])
def test_a_hostile_input_file_is_one_line(capsys, tmp_path, option, content, word):
    p = tmp_path / ("in.csv" if option == "--random" else "in.toml")
    p.write_bytes(content)
    line = _one_line(capsys, ["respond", option, str(p), "--out", str(tmp_path / "x.nc")], where=tmp_path / "x.nc")
    assert word in line and len(line) < 400


def test_an_input_file_is_never_echoed_whole(capsys, tmp_path):
    p = tmp_path / "secret.csv"
    p.write_text("password=hunter2\n10,100,2\n")
    assert "hunter2" not in _one_line(capsys, ["respond", "--random", str(p)])
    p.write_text("f_lo,f_hi,psd\n10,100,the-secret-token-abcdefghijklmnop\n")
    line = _one_line(capsys, ["respond", "--random", str(p)])
    assert "psd is not a number" in line and "abcdefghijklmnop" not in line


@pytest.mark.parametrize("make, word", [(lambda p: os.mkfifo(p), "FIFO"), (lambda p: p.mkdir(), "directory"),
                                        (None, "device")])
def test_a_fifo_device_or_directory_as_input_is_named(capsys, tmp_path, make, word):
    p = tmp_path / "x.toml"
    if make is None:
        p = "/dev/null"
    else:
        make(p)
    assert word in _one_line(capsys, ["respond", "--excitation", str(p)])


@pytest.mark.parametrize("argv, word", [
    (["respond", "--sine", "frequency=30,amplitude=1", "--window", "1e308"], "at most 1e+06 s"),
    (["sweep", "--frequencies", "16", "--window", "1e300"], "at most 1e+06 s"),
    (["study", "--frequencies", "16", "--window", "1e300"], "at most 1e+06 s"),
    (["respond", "--sine", "frequency=30,amplitude=1", "--tool-mass", "-0"], "--tool-mass"),
    (["sweep", "--frequencies", "16", "--tool-mass", "-0"], "--tool-mass"),
])
def test_a_window_past_the_documented_accuracy_or_a_negative_zero_mass_is_refused(capsys, argv, word):
    assert word in _one_line(capsys, argv)


# -- a result never replaces its own input (21.4) -------------------------------------------------------------

@pytest.mark.parametrize("link", ["same", "symlink", "hardlink"])
def test_out_never_replaces_an_input(capsys, tmp_path, link):
    spectrum = tmp_path / "grinder.csv"
    spectrum.write_text("f_lo,f_hi,psd\n10,100,2\n")
    before = spectrum.read_bytes()
    out = spectrum if link == "same" else tmp_path / "out.csv"
    if link == "symlink":
        out.symlink_to(spectrum)
    elif link == "hardlink":
        os.link(spectrum, out)
    line = _one_line(capsys, ["respond", "--random", str(spectrum), "--acceleration", "--out", str(out)])
    assert "is the input file" in line
    assert spectrum.read_bytes() == before


def test_out_never_replaces_a_model_file(capsys, tmp_path):
    toml = tmp_path / "m.toml"
    toml.write_text(__import__("pathlib").Path(harmonic.__file__).parent.joinpath("models", "iso10068-z.toml")
                    .read_text())
    os.link(toml, tmp_path / "out.nc")
    line = _one_line(capsys, ["sweep", "--variants", str(toml), "--frequencies", "16", "--out",
                              str(tmp_path / "out.nc")])
    assert "is the input file" in line


# -- the rest of 21.4 ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, word", [
    (["respond", "--pulses", "peak=500,rate=30,width=4"], "did you mean width=4ms"),
    (["respond", "--sine", "frequency=30"], "amplitude is missing"),
])
def test_a_unitless_long_width_and_a_sine_without_amplitude_are_refused(capsys, argv, word):
    assert word in _one_line(capsys, argv)


@pytest.mark.parametrize("table", ["f_lo,f_hi,psd\n10,100,0\n", "centre,rms\n31.5,0\n63,0\n"])
def test_a_spectrum_without_power_is_refused(capsys, tmp_path, table):
    p = tmp_path / "zero.csv"
    p.write_text(table)
    assert "is 0: a spectrum without power" in _one_line(capsys, ["respond", "--random", str(p)])


def test_harmonics_far_past_the_validity_range_give_one_notice(capsys, tmp_path):
    assert main(["respond", "--variants", "iso10068-z", "--pulses", "peak=500,rate=30,width=4ms,harmonics=200",
                 "--out", str(tmp_path / "x.nc")]) == 0
    err = capsys.readouterr().err
    assert err.count("harmonic: notice:") == 1 and "10-500 Hz" in err
    assert main(["respond", "--variants", "iso10068-z", "--sine", "frequency=30,amplitude=1",
                 "--out", str(tmp_path / "y.nc")]) == 0
    assert "notice" not in capsys.readouterr().err


def test_help_to_a_full_device_fails():
    import subprocess
    import sys

    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "harmonic", "--help"], stdout=full, stderr=subprocess.PIPE,
                              text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "No space left" in proc.stderr


@pytest.mark.parametrize("argv", [["respond", "--variants", "iso10068-z", "--sine", "frequency=30,amplitude=1"],
                                  ["responses", "--variants", "iso10068-z", "--frequencies", "16", "30"]])
@pytest.mark.parametrize("suffix", [".nc", ".csv"])
def test_a_run_to_a_full_stdout_writes_no_file(tmp_path, argv, suffix):
    """The summary is printed (and flushed) before the file is published: a stdout that fails publishes nothing."""
    import subprocess
    import sys

    out = tmp_path / f"x{suffix}"
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "harmonic", *argv, "--out", str(out)], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "No space left" in proc.stderr and not out.exists() and list(tmp_path.iterdir()) == []


def test_a_closed_stdout_is_no_traceback(tmp_path):
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "harmonic", "sweep", "--variants", "iso10068-z", "--frequencies",
                           "16", "--out", str(tmp_path / "x.nc")], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          text=True, timeout=120, close_fds=True,
                          preexec_fn=lambda: __import__("os").close(1))
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr and (tmp_path / "x.nc").exists()


def test_study_progress_is_called_with_counts_that_sum_to_the_points():
    calls = []
    harmonic.study("iso10068-z", [16.0, 30.0], vary={"tool_mass": [2.0, 4.0, 6.0]}, progress=calls.append)
    assert all(isinstance(k, int) for k in calls) and sum(calls) == 3 * 2


def test_a_window_study_reports_progress_in_blocks():
    calls = []
    harmonic.montecarlo("iso10068-z", [16.0, 30.0], samples=300, seed=1, window=2.0, progress=calls.append)
    assert sum(calls) == 300 * 2 and len(calls) >= 2


@pytest.mark.filterwarnings("ignore::UserWarning")       # 1 s is short of settling: not what is tested here
def test_simulate_prints_no_bar_to_a_non_terminal(capfd):
    from validation.simulate import simulate

    simulate("iso10068-z", [16.0], 1.0, progress=True)
    assert capfd.readouterr().err == ""


# -- compare and plot on hand-made files (21.5) ---------------------------------------------------------------

def _edited(tmp_path, name, edit):
    ds = harmonic.sweep("all", [16.0, 30.0, 60.0, 90.0], window=300.0)
    ds = edit(ds.copy(deep=True))
    path = tmp_path / name
    io_encoded = harmonic.io.encode(ds)
    io_encoded.to_netcdf(path, engine="h5netcdf")          # as another program would, unchecked
    return str(path)


def _set(**attrs):
    return lambda ds: ds.assign_attrs(**attrs)


def _drop(name):
    def edit(ds):
        del ds.attrs[name]
        return ds
    return edit


def _values(var, value):
    def edit(ds):
        ds[var][:] = value
        return ds
    return edit


@pytest.mark.parametrize("edit, word", [
    (_set(window="abc"), "attribute window must be a number > 0, got 'abc'"),
    (_set(force_amplitude="lots"), "attribute force_amplitude must be a number > 0, got 'lots'"),
    (_drop("tool_mass"), "the attribute tool_mass is missing"),
    (_values("total", np.nan), "the total power is zero or NaN everywhere"),
    (_values("total", 0.0), "the total power is zero or NaN everywhere"),
    (_values("total", np.inf), "holds inf"),
    (_values("inertia", -1.0), "negative powers"),
    (_values("share", 1e300), "outside [0, 100] %"),
    (lambda ds: ds.isel(frequency=[0, 0, 1]), "a frequency appears twice"),
])
@pytest.mark.parametrize("command", ["compare", "plot"])
def test_a_hand_made_file_is_one_line_for_compare_and_plot(capsys, tmp_path, edit, word, command):
    path = _edited(tmp_path, "x.nc", edit)
    argv = [command, path] + (["--out", str(tmp_path / "figs")] if command == "plot" else [])
    assert word in _one_line(capsys, argv)


def test_variant_names_with_terminal_escapes_are_printed_escaped(capsys, tmp_path):
    path = _edited(tmp_path, "x.nc", lambda ds: ds.assign_coords(
        variant=["iso10068-z", "\x1b[31mred\x1b[0m", "b", "c", "d"]))
    assert main(["compare", path]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\\x1b[31mred" in out


@pytest.mark.parametrize("command", ["fit", "exposure", "respond"])
def test_new_commands_never_write_over_their_input(tmp_path, command, capsys):
    """fit DATA --out DATA, exposure FILE --out FILE, respond --recording FILE --out FILE: refused, input intact."""
    from harmonic.cli import main

    data = tmp_path / ("z.csv" if command != "fit" else "z.toml")
    if command == "fit":
        data.write_text('name = "one"\ndrive = "z1"\n[points.z1]\nmass = 1.0\n[[elements]]\n'
                        'between = ["ground", "z1"]\nk = 1000.0\nc = 10.0\n')
        argv = ["fit", str(tmp_path / "missing.csv"), "--model", str(data), "--free", "z1.mass", "--out", str(data)]
    else:
        data.write_text("x\n1.0\n")
        argv = (["exposure", str(data), "--duration", "1h", "--out", str(data)] if command == "exposure" else
                ["respond", "--recording", str(data), "--out", str(data)])
    before = data.read_bytes()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "input file" in err, err
    assert data.read_bytes() == before


# -- harmonic validate --quick is quick and crosses every path; bars on a terminal only (21.4) -----------------

class _Terminal(__import__("io").StringIO):
    """A stderr that says it is a terminal."""

    def isatty(self):
        return True


def _assert_bar(monkeypatch, tty: bool, run, words, bar: bool) -> None:
    """``run()`` exits 0 with stderr a terminal (or not): a bar naming ``words`` iff ``bar``, else nothing at all."""
    stream = _Terminal() if tty else __import__("io").StringIO()
    monkeypatch.setattr("sys.stderr", stream)
    assert run() == 0
    assert all(w in stream.getvalue() for w in words) is bar, stream.getvalue()
    if not bar:
        assert stream.getvalue() == ""


def _stub_validate(monkeypatch):
    """validation.cli with its two cross-checks replaced by recorders (the tests simulate nothing)."""
    from validation import crosscheck as cc
    from validation import forced

    calls = {}
    real = cc.crosscheck

    def crosscheck(variants, frequency, duration, **kw):
        calls["crosscheck"] = (variants, frequency, duration, kw)
        from harmonic import Element, Model, Point

        osc = Model(name="osc", id="osc", drive="z1", points=(Point("z1", "mass", 1.0),),
                    elements=(Element(("ground", "z1"), k=4000.0, c=20.0),))
        return real([osc], [10.0], 5.0, settings=["tight"], tool_mass=0.0, progress=kw["progress"], series=False)

    def excitations(*, quick, progress):
        calls["excitations"] = quick
        for text in ("pulses", "random"):
            if progress:
                progress(text)
        return {"rows": [], "passed": True, "seconds": 0.0}

    monkeypatch.setattr(cc, "crosscheck", crosscheck)
    monkeypatch.setattr(forced, "crosscheck_excitations", excitations)
    return calls


def test_validate_quick_runs_one_case_of_each_path(monkeypatch, capsys):
    from validation import cli

    calls = _stub_validate(monkeypatch)
    assert cli.main(["--quick"]) == 0
    variants, frequency, duration, kw = calls["crosscheck"]
    assert (list(variants), list(frequency), duration) == (["iso10068-z"], [16.0], 20.0)
    assert list(kw["settings"]) == ["tight", "paper"] and calls["excitations"] is True
    assert cli.main(["--quick", "--frequencies", "30", "--duration", "5"]) == 0     # given values still win
    assert (list(calls["crosscheck"][1]), calls["crosscheck"][2]) == ([30.0], 5.0)


@pytest.mark.parametrize("tty, argv, bar", [(True, [], True), (True, ["--quiet"], False), (True, ["-q"], False),
                                            (False, [], False)])
def test_validate_shows_bars_on_a_terminal_only(monkeypatch, capsys, tty, argv, bar):
    from validation import cli

    _stub_validate(monkeypatch)
    _assert_bar(monkeypatch, tty, lambda: cli.main(["--quick", *argv]), ("excitations", "random"), bar)


@pytest.mark.parametrize("tty, argv, bar", [(True, [], True), (True, ["--quiet"], False), (False, [], False)])
def test_bench_shows_a_bar_over_its_sections_on_a_terminal_only(monkeypatch, capsys, tty, argv, bar):
    import sys
    import types

    from validation import benchmark as b

    section = types.ModuleType("validation._stub_bar_section")
    section.run = lambda *, quick: {"quick": quick}
    section.render = lambda result: "## Stub\n"
    monkeypatch.setitem(sys.modules, section.__name__, section)
    monkeypatch.setattr(b, "SECTIONS", [section.__name__])
    monkeypatch.setattr(b, "machine", lambda: {})
    _assert_bar(monkeypatch, tty, lambda: b.main(["--quick", *argv]), ("bench", "_stub_bar_section"), bar)


def test_the_quick_excitation_crosscheck_passes_against_the_exact_pulses():
    """harmonic.respond solves pulse trains exactly: the time stepping steps the pulses themselves (was 3e-3 off
    with 20 harmonics), and the quick random records still bracket the closed form."""
    from validation.forced import TOLERANCE, crosscheck_excitations

    check = crosscheck_excitations(quick=True)
    pulses, bands = check["rows"]
    assert "dong2007-v2" in pulses["case"] and pulses["worst"] < 1e-3 * TOLERANCE, pulses
    assert bands["passed"] and check["passed"], check
