"""harmonic.respond: exactness for periodic and random excitation, balance, scaling, Dataset contract."""

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

import harmonic
from harmonic.errors import HarmonicError
from harmonic.excitation import Periodic, PulseTrain, RandomBands, Sine
from harmonic.model import Element, Model, Point
from harmonic.quantities import unit_response
from harmonic.quantities import element_segments
from harmonic.respond import respond
from harmonic.sweep import model_arrays
from harmonic.weighting import wh

KINDS = ("inertia", "loss", "elasticity")
POWERS = (*KINDS, "total", "input_power", "absorbed", "absorbed_segment", "a_rms", "a_hw")


def _v(ds, name):
    return ds[name].values


def test_sine_equals_sweep():
    ds = respond("all", Sine(30.0, 200.0))
    sw = harmonic.sweep("all", [30.0])
    for k in (*KINDS, "total", "share"):
        np.testing.assert_allclose(_v(ds, k)[:, 0], _v(sw, k), rtol=1e-13, atol=0)


@pytest.mark.parametrize("quantity", ["force", "acceleration"])
def test_one_harmonic_periodic_equals_sine(quantity):
    a = respond("all", Sine(16.0, 50.0, quantity=quantity))
    b = respond("all", Periodic(16.0, [50.0], quantity=quantity))
    for k in POWERS:
        x, y = _v(a, k), _v(b, k)
        ok = np.isfinite(x)
        np.testing.assert_array_equal(ok, np.isfinite(y))
        # Two routes to the same steady solve (Sine: one frequency; Periodic: a sum of one harmonic), so the
        # velocities agree to a few eps (d). The powers of the dampers, c |V_a - V_b|^2 / 2, lose digits where
        # the two ends move nearly alike: relative error 2 d (|V_a| + |V_b|) / |V_a - V_b|, and that ratio
        # reaches 106 at 16 Hz (Dong V4's z3-z4), so 2 * 4 eps * 106 = 2e-13 (measured 1.2e-14 on x86-64-v2,
        # 1e-14 on AVX-512). Every other power: a few eps (measured 9e-16), held to 1e-14.
        rtol = 2e-13 if k in ("absorbed", "absorbed_segment") else 1e-14
        np.testing.assert_allclose(y[ok], x[ok], rtol=rtol, atol=0, err_msg=k)


def _brute_force(model, freqs, F, samples=6000):
    """RMS powers by dense explicit time sampling of the harmonic sum (no FFT), exact for N > 4H."""
    m, C, K = model_arrays(model)
    w = 2 * np.pi * np.asarray(freqs)
    H = unit_response(m, C, K, w, model.drive_index)
    Z = F[:, None] * H
    t = np.arange(samples) / samples / freqs[0]
    e = np.exp(1j * np.outer(t, w))                                      # (N, H)
    z = np.imag(e @ Z)
    v = np.imag(e @ (1j * w[:, None] * Z))
    a = np.imag(e @ (-(w[:, None] ** 2) * Z))
    rms = lambda p: np.sqrt(np.mean(p**2, axis=0))  # noqa: E731
    return {"inertia": m * rms(a * v), "loss": np.diag(C) * rms(v * v), "elasticity": np.diag(K) * rms(z * v)}


@pytest.mark.parametrize("shape", ["half-sine", "rectangular", "triangular"])
def test_pulse_train_powers_against_explicit_time_sampling(shape):
    p = PulseTrain(500.0, 25.0, 6e-3, shape=shape, harmonics=40)
    ds = respond("dong2007-v2", p.to_periodic())                # the harmonic sum of H = 40 (exact pulses: test_pulses_exact)
    k, F = p.coefficients()
    ref = _brute_force(harmonic.load("dong2007-v2"), 25.0 * k, F)
    for kind in KINDS:
        np.testing.assert_allclose(_v(ds, kind)[0, 0, 0], ref[kind], rtol=1e-12)


@pytest.mark.parametrize("excitation", [
    Sine(30.0, 200.0), Sine(90.0, 20.0, quantity="acceleration"),
    Periodic(20.0, {1: 100.0, 2: 30j, 5: -10.0}, mean=40.0), Periodic(20.0, [5.0, 2j], quantity="acceleration"),
    PulseTrain(500.0, 30.0, 4e-3), PulseTrain(50.0, 40.0, 2e-3, shape="rectangular", quantity="acceleration"),
    RandomBands([(5.0, 20.0, 4.0), (20.0, 200.0, 1.0), (300.0, 900.0, 0.1)]),
    RandomBands.third_octave([16, 20, 25, 31.5, 40], [1.0, 2.0, 3.0, 2.0, 1.0], quantity="acceleration"),
], ids=lambda e: type(e).__name__)
def test_power_balance_mean_input_equals_total_absorbed(excitation):
    ds = respond("all", excitation)
    np.testing.assert_allclose(_v(ds, "absorbed_segment").sum(-1), _v(ds, "input_power"), rtol=1e-12)
    np.testing.assert_allclose(np.nansum(_v(ds, "absorbed"), -1), _v(ds, "input_power"), rtol=1e-12)
    assert np.all(_v(ds, "input_power") > 0)


def test_narrow_random_band_converges_to_the_sine():
    """Band (f - d, f + d), PSD s^2 / (4 d): variance s^2 / 2 as the sine's. Means and mean squares converge
    to the sine's as O(d^2); the RMS of each power product is sqrt(2) times the sine's (Gaussian vs sine)."""
    f, F0 = 30.0, 200.0
    sine = respond("all", Sine(f, F0))
    errors = []
    for d in (0.1, 0.01):
        r = respond("all", RandomBands([(f - d, f + d, F0**2 / (4 * d))]))
        err = 0.0
        for k, factor in [("inertia", math.sqrt(2)), ("loss", math.sqrt(2)), ("elasticity", math.sqrt(2)),
                          ("input_power", 1.0), ("absorbed", 1.0), ("a_rms", 1.0), ("a_hw", 1.0)]:
            x, y = _v(r, k), _v(sine, k) * factor
            ok = np.isfinite(y)
            err = max(err, float(np.max(np.abs(x[ok] / y[ok] - 1))))
        errors.append(err)
    assert errors[0] < 2e-4 and errors[1] < 2e-6 and errors[1] < errors[0] / 50       # O(d^2)


@pytest.mark.parametrize("quantity", ["force", "acceleration"])
def test_random_spectral_integrals_against_adaptive_quadrature(quantity):
    name = "iso10068-z"
    bands = [(1.0, 8.0, 3.0), (8.0, 300.0, 1.0)]
    r = respond(name, RandomBands(bands, quantity=quantity))
    model = harmonic.load(name)
    m, C, K = model_arrays(model)
    d = model.drive_index

    def g(f, j, p):
        w = 2 * np.pi * f
        H = unit_response(m, C, K, np.array([w]), d)[0]
        val = abs(H[j]) ** 2 * w ** (2 * p)
        return val / (w**4 * abs(H[d]) ** 2) if quantity == "acceleration" else val

    def moment(j, p):
        return sum(S * quad(g, lo, hi, args=(j, p), epsabs=0, epsrel=1e-13, limit=2000,
                            points=[x for x in (2.3, 2.4, 5.0, 6.0) if lo < x < hi] or None)[0]
                   for lo, hi, S in bands)

    Ev = np.array([moment(j, 1) for j in range(model.n)])
    Ez = np.array([moment(j, 0) for j in range(model.n)])
    np.testing.assert_allclose(_v(r, "loss")[0, 0, 0], math.sqrt(3) * np.diag(C) * Ev, rtol=1e-10)
    np.testing.assert_allclose(_v(r, "elasticity")[0, 0, 0], np.diag(K) * np.sqrt(Ez * Ev), rtol=1e-10)
    assert float(r.integration_error.max()) <= 1e-9
    if quantity == "acceleration":                       # the prescribed acceleration PSD integrates to a_rms^2
        assert abs(float(r.a_rms.squeeze()) / math.sqrt(21 + 292) - 1) < 1e-12


def test_prescribed_periodic_acceleration_is_reproduced_at_the_drive_point():
    A = {1: 3.0, 2: 1j, 4: -0.5 + 0.5j}
    ds = respond("all", Periodic(25.0, A, quantity="acceleration"))
    amp = np.array([3.0, 1.0, 0.0, abs(-0.5 + 0.5j)])
    f = 25.0 * np.arange(1, 5)
    np.testing.assert_allclose(_v(ds, "a_rms"), math.sqrt(np.sum(amp**2) / 2), rtol=1e-13)
    np.testing.assert_allclose(_v(ds, "a_hw"), math.sqrt(np.sum(np.abs(wh(f)) ** 2 * amp**2) / 2), rtol=1e-13)


def _one_mass(k=2000.0, c=8.0, mass=1.5):
    return Model(name="one mass", drive="z1", points=(Point("z1", "mass", mass, segment="hand-tool"),),
                 elements=(Element(("ground", "z1"), k=k, c=c),), tool_mass=0.5)


def test_static_deflection_only_changes_the_elasticity():
    model = _one_mass()
    e = Periodic(10.0, [20.0], mean=50.0)
    off, on = respond(model, e, tool_mass=0.5), respond(model, e, tool_mass=0.5, static=True)
    for k in ("inertia", "loss", "input_power", "a_hw"):
        np.testing.assert_array_equal(_v(on, k), _v(off, k))
    w = 2 * np.pi * 10.0
    Z = 20.0 / (2000.0 - w**2 * 2.0 + 1j * w * 8.0)
    z0 = 50.0 / 2000.0
    V2 = abs(w * Z) ** 2
    # RMS^2 of k (z0 + z) v = k^2 (z0^2 |V|^2 / 2 + |Z|^2 |V|^2 / 8); mean(z v^2) = 0
    expected = 2000.0 * math.sqrt(z0**2 * V2 / 2 + abs(Z) ** 2 * V2 / 8)
    assert abs(float(on.elasticity.squeeze()) / expected - 1) < 1e-13
    assert float(off.static_force.squeeze()) == 50.0 and off.attrs["static"] == "excluded"


@settings(max_examples=15, deadline=None)
@given(s=st.floats(0.05, 20.0), kind=st.sampled_from(["pulse", "random", "periodic"]))
def test_powers_scale_with_the_square_of_the_excitation(s, kind):
    if kind == "pulse":
        a, b = PulseTrain(100.0, 30.0, 5e-3, harmonics=20), PulseTrain(100.0 * s, 30.0, 5e-3, harmonics=20)
    elif kind == "random":
        a, b = RandomBands([(10.0, 80.0, 1.0)]), RandomBands([(10.0, 80.0, 1.0)], scale=s**2)
    else:
        a, b = Periodic(12.0, [3.0, 1j], quantity="acceleration"), \
            Periodic(12.0, [3.0 * s, 1j * s], quantity="acceleration")
    x, y = respond("iso10068-z", a), respond("iso10068-z", b)
    for k in (*KINDS, "total", "input_power", "absorbed"):
        np.testing.assert_allclose(_v(y, k), s**2 * _v(x, k), rtol=1e-11)
    np.testing.assert_allclose(_v(y, "a_hw"), s * _v(x, "a_hw"), rtol=1e-12)
    np.testing.assert_allclose(_v(y, "share"), _v(x, "share"), rtol=1e-11)


def test_harmonic_sums_converge_to_the_exact_pulse_train():
    """Half-sine pulses as harmonic sums (|F_k| ~ 1/k^2): the error against the exact train falls as H^-3."""
    p = PulseTrain(500.0, 30.0, 4e-3)
    exact = float(respond("dong2007-v2", p).total.squeeze())
    errors = [abs(float(respond("dong2007-v2", PulseTrain(500.0, 30.0, 4e-3, harmonics=h).to_periodic())
                        .total.squeeze()) / exact - 1) for h in (50, 100, 200)]
    assert errors[2] < errors[1] < errors[0] < 1e-3
    assert 5 < errors[0] / errors[1] < 12 and 5 < errors[1] / errors[2] < 12         # ~2^3


def test_array_parameter_and_list_become_the_excitation_dimension():
    ds = respond("all", PulseTrain(500.0, [20.0, 40.0, 60.0], 4e-3, harmonics=10))
    assert ds.sizes["excitation"] == 3 and ds.rate.values.tolist() == [20.0, 40.0, 60.0]
    assert ds.rate.attrs["units"] == "Hz" and np.isnan(ds.frequency.values[0])
    one = respond("all", PulseTrain(500.0, 40.0, 4e-3, harmonics=10))
    np.testing.assert_array_equal(_v(ds, "total")[:, 1], _v(one, "total")[:, 0])
    assert one.frequency.values.tolist() == [40.0]
    mixed = respond("iso10068-z", [Sine(16.0), RandomBands([(10.0, 20.0, 1.0)])])
    assert mixed.excitation_kind.values.tolist() == ["sine", "random"]
    assert np.isnan(mixed.integration_error.values[0, 0, 0]) and mixed.integration_error.values[0, 1, 0] < 1e-9


def test_dataset_contract_and_compare():
    ds = respond("all", [PulseTrain(500.0, 30.0, 4e-3), RandomBands([(20.0, 500.0, 2.0)])])
    for name, var in ds.variables.items():
        if name in ds.data_vars or var.dtype.kind == "f":
            assert "long_name" in var.attrs, name
            if name in ds.data_vars:
                assert "units" in var.attrs, name
    c = harmonic.compare(ds)
    assert c.relative_error.dims == ("variant", "excitation", "frequency")
    np.testing.assert_allclose(c.segment_share.sel(variant="iso10068-z").sum("segment"), 100.0)
    np.testing.assert_allclose(c.ig.sel(variant="iso10068-z"), 100.0)
    with pytest.raises(HarmonicError, match="include it in the variants"):
        harmonic.compare(respond("dong2007-v1", Sine(16.0)))


def test_element_segments_give_the_paper_segments():
    assert element_segments(harmonic.load("dong2007-v1")) == (
        "shoulder-arm", "elbow-forearm-wrist", "hand-tool", "hand-tool", "hand-tool")   # z2-z3: z3 is farther out


def test_bad_calls():
    with pytest.raises(HarmonicError, match="excitation must be a Sine"):
        respond("all", 200.0)
    with pytest.raises(HarmonicError, match="excitation\\[0\\]: in a list"):
        respond("all", [PulseTrain(500.0, [20.0, 30.0], 4e-3)])


# ----------------------------------------------------------------------------- command line
from harmonic.cli import main as cli  # noqa: E402


def test_cli_respond_writes_nc_and_csv_and_plots(tmp_path, capsys):
    nc = tmp_path / "r.nc"
    assert cli(["respond", "--variants", "iso10068-z,dong2007-v2", "--pulses",
                "peak=500,rate=20:40:3,width=4ms,harmonics=30", "--out", str(nc)]) == 0
    ds = harmonic.io.read(nc)
    ref = respond("iso10068-z,dong2007-v2", PulseTrain(500.0, [20.0, 30.0, 40.0], 4e-3, harmonics=30))
    np.testing.assert_array_equal(ds.total.values, ref.total.values)
    assert "iso10068-z" in capsys.readouterr().out
    csv = tmp_path / "r.csv"
    bands = tmp_path / "b.csv"
    bands.write_text("# a grinder\ncentre,rms\n63,2\n80,3\n100,2\n")
    assert cli(["respond", "--variants", "iso10068-z", "--random", str(bands), "--acceleration",
                "--out", str(csv)]) == 0
    head = csv.read_text().splitlines()
    assert head[0] == ",".join(harmonic.io.CSV_COLUMNS)
    a_rms = [r for r in head if ",a_rms," in r][0]
    assert abs(float(a_rms.split(",")[-2]) / math.sqrt(4 + 9 + 4) - 1) < 1e-12
    toml = tmp_path / "e.toml"
    toml.write_text('[[excitation]]\nkind = "sine"\nfrequency = 30\namplitude = 200\n'
                    '[[excitation]]\nkind = "periodic"\nfundamental = 30\nharmonics = [[1, 200.0]]\n')
    assert cli(["respond", "--variants", "iso10068-z", "--excitation", str(toml), "--out", str(nc)]) == 0
    ds = harmonic.io.read(nc)
    np.testing.assert_allclose(ds.total.values[0, 0], ds.total.values[0, 1], rtol=1e-14)
    assert cli(["plot", str(nc), "--out", str(tmp_path / "figs")]) == 0
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == [
        "distribution.png", "excitation-spectrum.png", "input-spectrum-2.png", "input-spectrum.png", "power.png"]
    assert cli(["respond", "--variants", "iso10068-z", "--pulses", "peak=500,rate=30,width=4ms,harmonics=10",
                "--window", "0.5", "--out", str(nc)]) == 0
    assert harmonic.io.read(nc).attrs["window"] == 0.5
    assert cli(["plot", str(nc), "--out", str(tmp_path / "wfigs")]) == 0
    assert sorted(p.name for p in (tmp_path / "wfigs").iterdir()) == ["distribution.png", "excitation-spectrum.png",
                                                                          "power.png"]


@pytest.mark.parametrize("args,files,message", [
    (["--pulses", "peak=500,rate=30,width=40ms"], {}, "PulseTrain.width must be below 1 / rate"),
    (["--pulses", "peak=500,rate=0,width=4ms"], {}, "PulseTrain.rate must be > 0"),
    (["--pulses", "peak=500,rate=30,width=-1ms"], {}, "PulseTrain.width must be > 0"),
    (["--pulses", "peak=500,rate=30,width=4ms,harmonics=0"], {}, "harmonics must be a whole number >= 1"),
    (["--pulses", "peak=500,rate=30,width=4ms,harmonics=1000000000000"], {}, "of memory"),
    (["--pulses", "peak=500,rate=30,width=4ms,colour=red"], {}, "unknown key 'colour'"),
    (["--pulses", "peak=500,rate=30,width=4kg"], {}, "unknown unit 'kg'"),
    (["--random", "{b}"], {"b": "f_lo,f_hi,psd\n10,20,-1\n"}, "band 1 PSD must be >= 0 and finite, got -1.0"),
    (["--random", "{b}"], {"b": "f_lo,f_hi,psd\n10,20,nan\n"}, "band 1 PSD must be >= 0 and finite, got nan"),
    (["--random", "{b}"], {"b": "f_lo,f_hi,psd\n30,40,1\n10,20,1\n"}, "must be sorted by frequency"),
    (["--random", "{b}"], {"b": "f_lo,f_hi,psd\n10,30,1\n20,40,1\n"}, "overlaps band 1"),
    (["--random", "{b}"], {"b": "lo,hi\n10,30\n"}, "needs the header f_lo,f_hi,psd or centre,rms"),
    (["--excitation", "{b}"], {"b": 'kind = "pulses"\npeak = 500\nrate = 30\nwidth = 0.004\nblows = 3\n'},
     "unknown key 'blows' for kind 'pulses'"),
    (["--excitation", "{b}"], {"b": 'kind = "hammer"\n'}, "kind must be one of"),
    (["--random", "{b}", "--window", "300"], {"b": "f_lo,f_hi,psd\n10,20,1\n"}, "not offered for a random"),
    (["--pulses", "peak=500,rate=30,width=4ms", "--out", "{dir}/x.txt"], {}, "suffix"),
])
def test_cli_respond_bad_input_one_line_exit_2_nothing_written(tmp_path, capsys, args, files, message):
    paths = {}
    for name, text in files.items():
        paths[name] = tmp_path / f"{name}.in"
        paths[name].write_text(text)
    argv = [a.format(dir=tmp_path, **{k: str(v) for k, v in paths.items()}) for a in args]
    out = tmp_path / "out.nc"
    if "--out" not in argv:
        argv += ["--out", str(out)]
    before = sorted(p.name for p in tmp_path.iterdir())
    assert cli(["respond", "--variants", "iso10068-z", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("harmonic: error: ") and re.search(message, err[0]), err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


# ----------------------------------------------------------------------------- time-domain cross-check
@pytest.mark.parametrize("static", [False, True])
def test_time_stepping_agrees_with_the_closed_form(static):
    from validation.forced import simulate_periodic

    e = Periodic(25.0, {1: 80.0, 2: 30j, 5: -20.0 + 5j}, mean=60.0)
    num = simulate_periodic("dong2007-v2", e, static=static, rtol=1e-9)
    ref = respond("dong2007-v2", e, static=static)
    for k in ("inertia", "loss", "elasticity", "input_power", "absorbed", "a_rms", "a_hw"):
        np.testing.assert_allclose(np.atleast_1d(num[k]), ref[k].values.ravel()[:np.atleast_1d(num[k]).size],
                                   rtol=1e-6)


@pytest.mark.portable
def test_committed_impact_report_matches_the_code():
    """Number by number: each cell to one unit of its last printed digit (tests/reportcheck.py says why)."""
    from pathlib import Path

    from reportcheck import assert_numbers_match

    from harmonic.reports.impact import compute, render

    committed = (Path(__file__).resolve().parents[1] / "reports" / "impact-tools.md").read_text(encoding="utf-8")
    assert_numbers_match(committed, render(compute()), name="reports/impact-tools.md (python -m harmonic.reports.impact)")


def test_benchmark_section_runs_quick():
    from validation.bench.excitations import render, run

    r = run(quick=True)
    assert set(r["items"]) == {"pulses", "pulses-h100-baseline", "pulses-one", "pulses-one-h100-baseline",
                               "pulses-batch", "pulses-batch-h100-baseline", "pulses-sweep-baseline", "random",
                               "random-quad_vec-baseline"}
    assert all(t > 0 for t in r["items"].values()) and r["integration_error"] < 1e-9
    assert render(r).startswith("## Excitations")


# ----------------------------------------------------------------------------- window from rest
@pytest.mark.parametrize("f,T", [(16.0, 0.02), (30.0, 0.7), (90.0, 300.0), (16.0, 1e6)])
def test_window_of_a_sine_equals_the_sweep_window(f, T):
    a = respond("all", Sine(f, 200.0), window=T)
    b = harmonic.sweep("all", [f], window=T)
    for k in (*KINDS, "total", "share"):
        np.testing.assert_allclose(_v(a, k)[:, 0], _v(b, k), rtol=1e-11)
    assert a.attrs["measure"] == "window" and a.attrs["window"] == T


@pytest.mark.parametrize("static", [True])                     # the mean force applied from rest too
def test_window_of_a_periodic_force_against_time_stepping_from_rest(static):
    from validation.forced import simulate_periodic

    e = Periodic(25.0, {1: 80.0, 2: 30j, 5: -20.0 + 5j}, mean=60.0)
    T = 0.17                                                  # not a whole number of periods
    num = simulate_periodic("dong2007-v2", e, static=static, rtol=1e-10, window=T)
    ref = respond("dong2007-v2", e, static=static, window=T)
    for k in ("inertia", "loss", "elasticity", "input_power", "absorbed", "a_rms", "a_hw"):
        np.testing.assert_allclose(np.atleast_1d(num[k]), ref[k].values.ravel()[:np.atleast_1d(num[k]).size],
                                   rtol=1e-6)


def test_window_tends_to_the_steady_state_and_is_refused_where_not_offered():
    e = PulseTrain(500.0, 30.0, 4e-3, harmonics=10)
    steady, long = respond("dong2007-v3", e), respond("dong2007-v3", e, window=1e5)
    np.testing.assert_allclose(_v(long, "total"), _v(steady, "total"), rtol=1e-4)
    with pytest.raises(HarmonicError, match="not offered for a random excitation"):
        respond("all", RandomBands([(10.0, 20.0, 1.0)]), window=10.0)
    with pytest.raises(HarmonicError, match="not offered for a prescribed acceleration"):
        respond("all", Sine(30.0, 1.0, quantity="acceleration"), window=10.0)
    with pytest.raises(HarmonicError, match="window must be > 0 and finite"):
        respond("all", e, window=-1.0)
