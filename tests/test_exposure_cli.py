"""harmonic exposure and harmonic respond --recording: table, JSON, files, one-line errors with nothing written."""

import json

import numpy as np
import pytest

import harmonic
from harmonic.cli import main
from harmonic.synthetic import grinder, rotary_hammer


def _csv(path, rec):
    t = np.arange(rec.shape[1]) / rec.rate
    with open(path, "w") as fh:
        fh.write("time,x,y,z\n")
        for row in np.column_stack([t, rec.samples.T]):
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    return str(path)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    h, g = rotary_hammer(seconds=1.0, rate=4096.0), grinder(seconds=1.0, rate=4096.0)
    return _csv(d / "hammer.csv", h), _csv(d / "grinder.csv", g), h, g


def test_table_and_verdict(files, capsys):
    hammer, _, h, _ = files
    assert main(["exposure", hammer, "--duration", "1.5h"]) == 0
    out = capsys.readouterr().out
    ds = harmonic.exposure(h, durations=1.5)
    assert f"A(8) = {float(ds.A8):.3g} m/s^2: {ds.attrs['verdict']}" in out
    assert "hammer.csv" in out and "to action" in out


def test_json_one_task_and_several(files, capsys):
    hammer, grind, h, g = files
    assert main(["exposure", hammer, "--duration", "90min", "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    for key in ("a_hw", "a_hv", "A8", "points", "time_to_action", "time_to_limit", "years_to_blanching"):
        assert key in one
    ds = harmonic.exposure(h, durations=1.5)
    assert one["a_hw"]["z"] == pytest.approx(ds.a_hw.sel(axis="z").item(), rel=1e-12)
    assert one["A8"] == pytest.approx(float(ds.A8), rel=1e-12)
    assert main(["exposure", hammer, grind, "--duration", "1.5h,2h", "--json"]) == 0
    two = json.loads(capsys.readouterr().out)
    assert [t["task"] for t in two["tasks"]] == ["hammer.csv", "grinder.csv"]
    assert two["A8"] == pytest.approx(float(harmonic.exposure([h, g], durations=[1.5, 2.0]).A8), rel=1e-12)


def test_out_and_plot(files, tmp_path, capsys):
    hammer, _, _, _ = files
    out, figs = tmp_path / "e.nc", tmp_path / "figs"
    assert main(["exposure", hammer, "--duration", "2h", "--out", str(out), "--plot", str(figs)]) == 0
    ds = harmonic.io.read(out)
    assert "band_rms" in ds and ds.attrs["kind"] == "exposure"
    assert sorted(p.name for p in figs.iterdir()) == ["running-1.png", "spectra-1.png"]


def test_running_exponential_is_stored_and_drawn(files, tmp_path):
    hammer, _, h, _ = files
    out, figs = tmp_path / "e.nc", tmp_path / "figs"
    assert main(["exposure", hammer, "--duration", "2h", "--running", "exponential", "--out", str(out),
                 "--plot", str(figs)]) == 0
    ds = harmonic.io.read(out)
    ref = harmonic.exposure(h, durations=2.0, spectra=False, running="exponential")
    assert ds.attrs["running"] == "exponential" and (figs / "running-1.png").read_bytes()[:4] == b"\x89PNG"
    np.testing.assert_allclose(ds.running_a_hw.values, ref.running_a_hw.values, rtol=1e-12)


@pytest.mark.parametrize("args, match", [
    (["missing.csv", "--duration", "2h"], "no such file"),
    (["{hammer}", "--duration", "2h,1h"], "--duration: give one per file (1), got 2"),
    (["{hammer}", "--duration", "2 weeks"], "duration must be hours or text like 2h"),
    (["{hammer}", "--duration", "2h", "--method", "best"], "invalid choice: 'best'"),
])
def test_errors_one_line_exit_2_nothing_written(files, tmp_path, capsys, args, match):
    hammer = files[0]
    out = tmp_path / "e.nc"
    code = main(["exposure", *[a.format(hammer=hammer) for a in args], "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and match in err and err.count("\n") == 1 and err.startswith("harmonic: error:")
    assert not out.exists()


def test_respond_recording_triaxial(files, tmp_path, capsys):
    _, grind, _, g = files
    out = tmp_path / "r.nc"
    assert main(["respond", "--recording", grind, "--as", "periodic", "--fmax", "300", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    ds = harmonic.io.read(out)
    ref = harmonic.respond({"x": "iso10068-x", "y": "iso10068-y", "z": "iso10068-z"}, g, as_="periodic",
                           fmax=300.0, tool_mass=6.0)
    np.testing.assert_allclose(ds.absorbed_segment_total.values, ref.absorbed_segment_total.values, rtol=1e-12)
    assert "a_hv" in text and "x+y+z" in text
    figures = tmp_path / "figures"
    assert main(["plot", str(out), "--out", str(figures)]) == 0     # harmonic plot draws a tri-axial file too
    assert (figures / "absorbed.png").stat().st_size > 0


def test_plots_return_their_axes(files):
    from harmonic.plot.exposure import plot_absorbed_axes, plot_band_spectra, plot_running

    _, _, h, _ = files
    ds = harmonic.exposure(h, durations=1.0)
    assert plot_band_spectra(ds).get_xlabel() == "one-third-octave band centre [Hz]"
    assert plot_running(ds).get_ylabel() == "running a_hw [m/s^2]"
    r = harmonic.respond({"x": "iso10068-x", "y": "iso10068-y", "z": "iso10068-z"}, h, as_="periodic", fmax=200.0)
    assert plot_absorbed_axes(r).get_ylabel() == "time-mean absorbed power [W]"
