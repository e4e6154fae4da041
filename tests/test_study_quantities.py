"""Studies, Monte Carlo and sensitivities over every quantity (issue 20 item 4).

References: each study value at a parameter point against the plain ``responses`` /
``respond`` call on the model with that parameter replaced (``dataclasses.replace``
through :meth:`Model.with_parameters`); the sensitivities against central
differences of the study; the force^2 law of the powers as a property.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import harmonic
from harmonic.contract import check
from harmonic.errors import HarmonicError
from harmonic.excitation import Periodic, PulseTrain, RandomBands, Sine
from harmonic.montecarlo import montecarlo, montecarlo_stats
from harmonic.respond import respond
from harmonic.responses import responses
from harmonic.sensitivity import sensitivity
from harmonic.study import study

F = np.array([6.0, 16.0, 60.0, 250.0])
ALL = ["input_power", "absorbed", "a_hw", "a_rms", "impedance", "apparent_mass", "transmissibility"]
RESPONSES = ("input_power", "absorbed", "absorbed_segment", "impedance", "apparent_mass", "transmissibility",
             "force_amplitude")


def rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    ok = ~np.isnan(b)
    assert a.shape == b.shape and np.array_equal(np.isnan(a), ~ok)
    return float(np.max(np.abs(a[ok] - b[ok])) / np.max(np.abs(b[ok])))


def replaced(variant: str, **values) -> harmonic.Model:
    """The catalog model (tool mass 6 kg) with parameters replaced (dataclasses.replace of points/elements)."""
    return harmonic.load(variant).with_parameters(tool_mass=6.0).with_parameters(**values)


@pytest.fixture(scope="module", params=[{"force": 120.0}, {"acceleration": 14.0}], ids=["force", "acceleration"])
def case(request):
    vary = {"z2-z4.c": [20.0, 55.0], "tool_mass": [1.0, 6.0]}
    ds = study(["iso10068-z", "dong2007-v2"], F, vary=vary, quantity=["powers", *ALL], **request.param)
    return request.param, vary, ds


def test_each_quantity_equals_responses_at_the_parameter_point(case):
    how, vary, ds = case
    check(ds)
    for c in vary["z2-z4.c"]:
        for tm in vary["tool_mass"]:
            r = responses(replaced("dong2007-v2", **{"z2-z4.c": c, "tool_mass": tm}), F, **how)
            at = ds.sel(variant="dong2007-v2", **{"z2-z4.c": c, "tool_mass": tm})
            for name in RESPONSES:
                got, want = at[name], r[name].isel(variant=0)
                assert rel(got.values, want.values) < 1e-12, name
                assert got.attrs == r[name].attrs, name           # one data contract: names, long names, units


def test_accelerations_equal_respond_of_the_sine(case):
    how, vary, ds = case
    quantity = "force" if "force" in how else "acceleration"
    exc = Sine(F, next(iter(how.values())), quantity)
    r = respond(replaced("dong2007-v2", **{"z2-z4.c": 55.0, "tool_mass": 1.0}), exc)
    at = ds.sel(variant="dong2007-v2", **{"z2-z4.c": 55.0, "tool_mass": 1.0})
    for name in ("a_hw", "a_rms", "input_power", "total"):
        assert rel(at[name].values, r[name].isel(variant=0, frequency=0).values) < 1e-12, name
        assert at[name].attrs["units"] == r[name].attrs["units"]
    assert at.a_hw.attrs == r.a_hw.attrs


def test_powers_equal_the_default_study(case):
    how, vary, ds = case
    plain = study(["iso10068-z", "dong2007-v2"], F, vary=vary, **how)
    for name in ("inertia", "loss", "elasticity", "total", "share", "displacement"):
        assert rel(ds[name].transpose(*plain[name].dims).values, plain[name].values) < 1e-12, name


def test_a_variant_lacking_the_parameter_is_nan(case):
    _, _, ds = case
    iso = ds.sel(variant="iso10068-z")
    assert bool(iso.input_power.isnull().all()) and "iso10068-z:z2-z4.c" in ds.attrs["missing_parameters"]


@pytest.mark.parametrize("exc", [PulseTrain(500.0, 30.0, 4e-3), Periodic(20.0, {1: 100.0, 3: 30j}),
                                 RandomBands(((10.0, 50.0, 4.0), (50.0, 200.0, 1.0)))],
                         ids=["pulse-train", "periodic", "random"])
def test_other_excitations_equal_respond(exc):
    ds = study("dong2007-v2", vary={"z3.mass": [0.5, 1.2]}, quantity=["absorbed", "a_hw", "powers"], excitation=exc)
    check(ds)
    r = respond(replaced("dong2007-v2", **{"z3.mass": 1.2}), exc)
    at = ds.sel(variant="dong2007-v2", **{"z3.mass": 1.2})
    for name in ("absorbed", "absorbed_segment", "a_hw", "total", "inertia", "force_rms"):
        assert rel(at[name].values, r[name].isel(variant=0, excitation=0).values) < 1e-12, name


def test_window_goes_through_respond():
    ds = study("iso10068-z", [16.0, 30.0], vary={"tool_mass": [2.0, 6.0]}, quantity="absorbed", window=2.0)
    r = respond(replaced("iso10068-z", tool_mass=2.0), Sine(30.0, 200.0), window=2.0)
    assert ds.attrs["measure"] == "window"
    assert rel(ds.absorbed_segment.sel(variant="iso10068-z", tool_mass=2.0, frequency=30.0).values,
               r.absorbed_segment.isel(variant=0, excitation=0, frequency=0).values) < 1e-12


def test_montecarlo_sample_equals_responses():
    ds = montecarlo("dong2007-v2", F, samples=40, seed=5, quantity=["absorbed", "impedance"], acceleration=10.0)
    check(ds)
    m = harmonic.load("dong2007-v2").with_parameters(tool_mass=6.0)
    for i in (0, 17, 39):
        x = ds.factor.isel(variant=0, sample=i)
        values = {str(p): m.parameters()[str(p)] * float(x.sel(parameter=p)) for p in ds.parameter.values}
        r = responses(dataclasses.replace(m).with_parameters(**values), F, acceleration=10.0)
        for name in ("absorbed_segment", "impedance"):
            assert rel(ds[name].isel(variant=0, sample=i).values, r[name].isel(variant=0).values) < 1e-12


def test_montecarlo_stats_equal_the_quantiles_of_montecarlo():
    kw = dict(samples=300, seed=3, quantity=["powers", "absorbed", "a_hw"], acceleration=10.0)
    s = montecarlo_stats(["iso10068-z", "dong2007-v2"], [16.0, 60.0], **kw)
    full = montecarlo(["iso10068-z", "dong2007-v2"], [16.0, 60.0], **kw)
    check(s)
    for name in ("absorbed_segment", "a_hw", "total"):
        want = full[name].quantile(s["quantile"].values, "sample").transpose(*s[name].dims)
        np.testing.assert_array_equal(s[name].values, want.values)
    np.testing.assert_allclose(s.a_hw_mean.values, full.a_hw.mean("sample").values, rtol=1e-13)


def test_dask_chunks_equal_in_memory():
    pytest.importorskip("dask")
    vary = {"tool_mass": np.linspace(1.0, 12.0, 6)}
    a = study("dong2007-v2", F, vary=vary, quantity=["absorbed", "impedance"])
    b = study("dong2007-v2", F, vary=vary, quantity=["absorbed", "impedance"], chunks={"tool_mass": 2}).compute()
    for name in ("absorbed", "absorbed_segment", "impedance"):
        np.testing.assert_array_equal(a[name].values, b[name].transpose(*a[name].dims).values)


@settings(max_examples=12, deadline=None)
@given(st.floats(0.1, 10.0), st.sampled_from(["iso10068-z", "dong2007-v1", "dong2007-v4"]))
def test_absorbed_and_input_power_scale_with_the_force_squared(k, variant):
    ds = study(variant, F, vary={"force": [50.0, 50.0 * k]}, quantity=["absorbed", "input_power", "a_hw"])
    a = ds.isel(force=0)
    b = ds.isel(force=1)
    np.testing.assert_allclose(b.absorbed_segment.values, k**2 * a.absorbed_segment.values, rtol=1e-12)
    np.testing.assert_allclose(b.input_power.values, k**2 * a.input_power.values, rtol=1e-12)
    np.testing.assert_allclose(b.a_hw.values, k * a.a_hw.values, rtol=1e-12)


@settings(max_examples=10, deadline=None)
@given(st.sampled_from(["z1.mass", "z3.mass", "z2-z4.k", "z2-z4.c", "ground-z1.c", "tool_mass"]),
       st.sampled_from(["input_power", "absorbed_segment", "a_hw", "impedance", "transmissibility", "total"]),
       st.booleans())
def test_sensitivity_is_the_central_difference_of_the_study(parameter, name, acceleration):
    how = {"acceleration": 10.0} if acceleration else {"force": 100.0}
    quantity = "powers" if name == "total" else "absorbed" if name.startswith("absorbed") else name
    s = sensitivity("dong2007-v2", F, quantity=quantity, **how)
    p0 = harmonic.load("dong2007-v2").with_parameters(tool_mass=6.0).parameters()[parameter]
    h = 1e-4
    ds = study("dong2007-v2", F, vary={parameter: [p0 * (1 - h), p0 * (1 + h)]}, quantity=quantity, **how)
    q = ds[name].isel(variant=0)
    fd = (np.log(q.isel({parameter: 1})) - np.log(q.isel({parameter: 0}))).values / (np.log1p(h) - np.log1p(-h))
    exact = s[name].sel(parameter=parameter).isel(variant=0).values
    # central difference: error ~ h^2 times the third log-derivative, well below 1e-6 here
    np.testing.assert_allclose(fd, exact, atol=1e-6, rtol=1e-6)


def test_sensitivity_results_follow_the_contract():
    s = sensitivity(["iso10068-z", "dong2007-v2"], [16.0], quantity=ALL, acceleration=10.0)
    check(s)
    assert s.impedance.dtype == complex and s.absorbed.dims == ("variant", "parameter", "frequency", "element")
    # prescribed handle motion: a_hw does not depend on any parameter
    assert float(abs(s.a_hw).max()) < 1e-12


@pytest.mark.parametrize("call, message", [
    (lambda: study("iso10068-z", [16.0], quantity="power"), "quantity: unknown 'power'"),
    (lambda: study("iso10068-z", quantity="impedance", excitation=PulseTrain(500.0, 30.0, 4e-3)),
     "quantity 'impedance' is a function of frequency"),
    (lambda: study("iso10068-z", [16.0], quantity="a_hw", excitation=Sine(16.0)), "do not give frequency"),
    (lambda: montecarlo_stats("iso10068-z", [16.0], samples=5, quantity="impedance"), "complex 'impedance'"),
    (lambda: sensitivity("iso10068-z", quantity="a_hw", excitation=PulseTrain(500.0, 30.0, 4e-3)),
     "takes a Sine only"),
])
def test_bad_requests_are_one_line(call, message):
    with pytest.raises(HarmonicError, match=message.replace("(", r"\(")) as e:
        call()
    assert "\n" not in str(e.value)


def test_cli_quantity_writes_and_plots(tmp_path, capsys):
    from harmonic.cli import study as cli
    from harmonic.cli.__main__ import main as harmonic_main

    out = tmp_path / "abs.nc"
    assert cli.main(["--variants", "iso10068-z", "--frequencies", "16", "60", "--vary", "tool_mass=2,6",
                     "--quantity", "absorbed", "--quantity", "a_hw", "--acceleration", "10rms",
                     "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "median absorbed power" in text and "median a_hw" in text
    ds = harmonic.io.read(out)
    check(ds)
    assert ds.attrs["excitation"] == "acceleration" and ds.absorbed_segment.dims[-1] == "segment"
    assert harmonic_main(["plot", str(out), "--out", str(tmp_path / "fig")]) == 0
    assert sorted(p.name for p in (tmp_path / "fig").iterdir()) == [
        "a_hw.png", "absorbed_segment-elbow-forearm-wrist.png", "absorbed_segment-hand-tool.png",
        "absorbed_segment-shoulder-arm.png"]


def test_cli_montecarlo_quantity_plots_its_distribution(tmp_path, capsys):
    from harmonic.cli import study as cli
    from harmonic.cli.__main__ import main as harmonic_main

    out = tmp_path / "mc.nc"
    assert cli.main(["--variants", "iso10068-z", "--monte-carlo", "30", "--seed", "1", "--quantity", "impedance",
                     "--quiet", "--out", str(out)]) == 0
    ds = harmonic.io.read(out)
    assert ds.impedance.dtype == complex and "sample" in ds.dims
    assert harmonic_main(["plot", str(out), "--out", str(tmp_path / "fig")]) == 0
    assert [p.name for p in (tmp_path / "fig").iterdir()] == ["impedance-quantiles.png"]
    same = montecarlo("iso10068-z", samples=30, seed=1, quantity="impedance").impedance
    np.testing.assert_array_equal(ds.impedance.values, same.values)      # the file holds the computed numbers
