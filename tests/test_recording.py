"""harmonic.Recording: reading CSV/TSV, WAV, NetCDF/zarr; pieces for large files; one-line errors."""

import numpy as np
import pytest
import scipy.io.wavfile as wavfile

import harmonic
from harmonic.errors import HarmonicError
from harmonic.recording import G, MIN_DURATION, MIN_RATE, Recording, check_for_wh


def _samples(n=3000, rate=3000.0, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    return t, np.stack([np.sin(2 * np.pi * 40 * t), 0.5 * rng.standard_normal(n), 2 * np.cos(2 * np.pi * 125 * t)])


def _write_csv(path, t, x, names=("time", "x", "y", "z"), sep=","):
    with open(path, "w") as fh:
        fh.write(sep.join(names) + "\n")
        for row in np.column_stack([t, x.T]):
            fh.write(sep.join(repr(float(v)) for v in row) + "\n")


def test_csv_time_column_exact_values(tmp_path):
    t, x = _samples()
    p = tmp_path / "r.csv"
    _write_csv(p, t, x)
    r = Recording.read(p)
    assert r.axes == ("x", "y", "z") and r.shape == x.shape and r.in_memory
    assert r.rate == pytest.approx(3000.0, rel=1e-12)
    np.testing.assert_array_equal(r.samples, x)              # repr round-trips float64


def test_tsv_given_rate_columns_and_g(tmp_path):
    t, x = _samples(500)
    p = tmp_path / "r.tsv"
    _write_csv(p, t, x, names=("t", "X", "handle_y", "Z"), sep="\t")
    r = Recording.read(p, rate=3000.0, columns=["Z", "X"], units="g")
    assert r.axes == ("Z", "X") and r.rate == 3000.0
    np.testing.assert_array_equal(r.values(), x[[2, 0]] * G)


def test_large_csv_is_read_in_pieces_and_matches(tmp_path, monkeypatch):
    import harmonic.recordfiles as rf

    monkeypatch.setattr(rf, "PIECE", 256)
    t, x = _samples(3000)
    p = tmp_path / "big.csv"
    _write_csv(p, t, x)
    lazy = Recording.read(p, memory=1000)
    assert not lazy.in_memory and lazy.shape == (3, 3000)
    pieces = list(lazy.pieces(700))
    assert [q.shape[1] for q in pieces][:1] == [700] and sum(q.shape[1] for q in pieces) == 3000
    np.testing.assert_array_equal(np.concatenate(pieces, axis=1), x)
    assert lazy.rate == pytest.approx(3000.0, rel=1e-9)


def test_gap_deep_in_a_large_csv_is_named_when_reached(tmp_path):
    t, x = _samples(3000)
    x[1, 2500] = np.nan
    p = tmp_path / "gap.csv"
    _write_csv(p, t, x)
    text = p.read_text().replace("nan", "")
    p.write_text(text)
    with pytest.raises(HarmonicError, match=r"gap.csv: axis 'y' has a gap \(NaN or inf\) at sample 2500") as e:
        Recording.read(p)
    assert "\n" not in str(e.value)
    lazy = Recording.read(p, memory=100)
    with pytest.raises(HarmonicError, match="at sample 2500"):
        list(lazy.pieces(1000))


@pytest.mark.parametrize("body, match", [
    ("time,x\n0,1\n0.001,2\n0.003,1\n0.004,1\n", r"uneven sampling: column 'time' steps 0.002 s at row 2"),
    ("x,y\n1,2\n3,4\n", r"no time column \('t' or 'time'\) and no rate given"),
    ("time,x\n0,1\n0.001,a\n", r"cannot read the values"),
    ("time,x\n0,1\n", r"needs at least 2 rows"),
])
def test_csv_errors_are_one_line(tmp_path, body, match):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(HarmonicError, match=match) as e:
        Recording.read(p)
    assert "\n" not in str(e.value) and "bad.csv" in str(e.value)


def test_missing_column_and_unknown_suffix(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("time,x\n0,1\n0.001,2\n")
    with pytest.raises(HarmonicError, match=r"r.csv: no column 'q' \(columns: time, x\)"):
        Recording.read(p, columns=["q"])
    q = tmp_path / "r.mat"
    q.write_text("")
    with pytest.raises(HarmonicError, match="unknown recording format '.mat'"):
        Recording.read(q)


def test_wav_integer_scale_and_clipping(tmp_path):
    rate = 8000
    t = np.arange(8000) / rate
    x = np.round(np.stack([np.sin(2 * np.pi * 50 * t), 0.5 * np.sin(2 * np.pi * 80 * t)]).T * 20000).astype(np.int16)
    p = tmp_path / "r.wav"
    wavfile.write(p, rate, x)
    with pytest.raises(HarmonicError, match="integer PCM needs the calibration scale"):
        Recording.read(p)
    r = Recording.read(p, scale=1e-3, columns=["x", "z"])
    assert r.axes == ("x", "z") and r.rate == 8000.0
    np.testing.assert_array_equal(r.values(), x.T * 1e-3)
    lazy = Recording.read(p, scale=1e-3, memory=10)
    assert not lazy.in_memory
    np.testing.assert_array_equal(lazy.values(), x.T * 1e-3)
    y = x.copy()
    y[4000:4003, 1] = 32767
    wavfile.write(p, rate, y)
    with pytest.raises(HarmonicError, match=r"r.wav: channel 'y' is clipped: 2 runs of 2 samples at the integer "
                                            r"full scale \(-32768/32767\), first at sample 4000") as e:
        Recording.read(p, scale=1e-3)
    assert "\n" not in str(e.value)
    assert Recording.read(p, scale=1e-3, allow_clipped=True).shape == (2, 8000)


def test_float_wav_needs_no_scale(tmp_path):
    x = np.linspace(-0.5, 0.5, 400).astype(np.float32)
    p = tmp_path / "f.wav"
    wavfile.write(p, 4000, x)
    r = Recording.read(p, units="g")
    np.testing.assert_array_equal(r.values()[0], x.astype(float) * G)


@pytest.mark.parametrize("suffix", [".nc", ".zarr"])
def test_netcdf_and_zarr_round_trip(tmp_path, suffix):
    t, x = _samples(1200)
    r = Recording(x, 3000.0, units="g", name="grinder")
    p = harmonic.io.write(r.to_dataarray().to_dataset(), tmp_path / f"r{suffix}")
    back = Recording.read(p)
    assert back.axes == r.axes and back.units == "g"
    assert back.rate == pytest.approx(3000.0, rel=1e-12)
    np.testing.assert_array_equal(back.samples, x)
    lazy = Recording.read(p, memory=10)
    np.testing.assert_array_equal(lazy.values(), x * G)


def test_a_recording_is_never_modified():
    x = np.ones((3, 10))
    r = Recording(x, 100.0, units="g")
    x[0, 0] = 5.0
    assert r.samples[0, 0] == 1.0 and not r.samples.flags.writeable
    r.values()
    assert r.samples[0, 0] == 1.0
    with pytest.raises(AttributeError):
        r.rate = 3.0


def test_rate_and_length_for_the_hand_arm_bands():
    check_for_wh(Recording(np.zeros(int(MIN_RATE)), MIN_RATE))
    with pytest.raises(HarmonicError, match="too low for the 1250 Hz band"):
        check_for_wh(Recording(np.zeros(3000), 2800.0))
    n = int(MIN_DURATION * 5000) - 1
    with pytest.raises(HarmonicError, match=r"too short for the 6.3 Hz band \(it needs >= 0.687 s"):
        check_for_wh(Recording(np.zeros(n), 5000.0))


@pytest.mark.parametrize("kwargs, match", [
    ({"samples": np.zeros((2, 1)), "rate": 10.0}, "at least 2 samples"),
    ({"samples": np.zeros(5), "rate": 0.0}, "rate must be > 0"),
    ({"samples": np.zeros(5), "rate": 10.0, "units": "mm/s"}, "units must be one of m/s\\^2, g"),
    ({"samples": np.zeros((2, 5)), "rate": 10.0, "axes": ("x", "x")}, "2 distinct non-empty names"),
])
def test_bad_recordings(kwargs, match):
    with pytest.raises(HarmonicError, match=match):
        Recording(**kwargs)


def test_exposure_of_a_file_backed_csv_equals_in_memory(tmp_path):
    from harmonic.synthetic import grinder

    r = grinder(seconds=2.0, rate=4096.0)
    p = tmp_path / "g.csv"
    _write_csv(p, np.arange(r.shape[1]) / r.rate, r.samples)
    mem, lazy = Recording.read(p), Recording.read(p, memory=1000)
    np.testing.assert_array_equal(lazy.tail(100), mem.tail(100))
    a = harmonic.exposure(mem, durations=1.0)
    b = harmonic.exposure(lazy, durations=1.0)
    for v in ("a_hw", "peak", "kurtosis", "running_a_hw", "band_rms"):
        np.testing.assert_allclose(a[v].values, b[v].values, rtol=1e-12)
    fft = harmonic.exposure(r, durations=1.0, method="fft", spectra=False)    # periodic record: filter ~ exact
    assert np.all(np.abs(20 * np.log10(a.a_hw.values / fft.a_hw.values)) < 0.01)


def test_time_gap_is_named(tmp_path):
    p = tmp_path / "tgap.csv"
    p.write_text("time,x\n0,1\n0.001,2\n,3\n0.003,1\n")
    with pytest.raises(HarmonicError, match=r"tgap.csv: column 'time' has a gap \(empty or NaN\) at row 2"):
        Recording.read(p)
