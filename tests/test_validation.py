"""The time-domain validation module: simulate, crosscheck, report and CLI.

The numeric answers must agree with harmonic's closed forms (window 1e-5, steady
1e-6, issue 3) on catalog cases and on seeded random models, and with a one-mass
oscillator solved by hand. The simulation must not call the closed forms.
"""

from __future__ import annotations

import doctest
import importlib
import math
import sys

import numpy as np
import pytest

import harmonic
from harmonic import Element, HarmonicError, Model, Point

from validation import TIGHT, Settings, simulate
from validation.cli import main
from validation.crosscheck import QUICK, TOLERANCES, crosscheck, relative_difference
from validation.report import FIGURE_NAME, REPORT_NAME, summary, tables, write_report

KINDS = ("inertia", "loss", "elasticity")
M_OSC, K_OSC, C_OSC, MN_OSC, F_OSC = 0.8, 6.0e3, 24.0, 0.4, 50.0    # sigma = C / 2M = 10 1/s


def oscillator(**over) -> Model:
    values = {"m": M_OSC, "k": K_OSC, "c": C_OSC} | over
    return Model(name="oscillator", id=over.get("id", "osc"), drive="z1",
                 points=(Point("z1", "mass", values["m"]),),
                 elements=(Element(("ground", "z1"), k=values["k"], c=values["c"]),), tool_mass=MN_OSC)


def hand_response(f: float, t: np.ndarray):
    """z, z', z'' of the one-mass oscillator from rest, by hand (steady part + damped free part)."""
    M, w = M_OSC + MN_OSC, 2 * math.pi * f
    Z = F_OSC / (K_OSC - w * w * M + 1j * w * C_OSC)
    sigma, wd = C_OSC / (2 * M), math.sqrt(K_OSC / M - (C_OSC / (2 * M)) ** 2)
    # steady z_s = Im(Z e^{iwt}); free part e^{-sigma t}(A cos wd t + B sin wd t) cancels z_s(0), z_s'(0)
    A = -Z.imag
    B = (-w * Z.real + sigma * A) / wd
    e, c, s = np.exp(-sigma * t), np.cos(wd * t), np.sin(wd * t)
    zs = np.imag(Z * np.exp(1j * w * t))
    vs = np.imag(1j * w * Z * np.exp(1j * w * t))
    acs = np.imag(-w * w * Z * np.exp(1j * w * t))
    zf = e * (A * c + B * s)
    vf = e * ((-sigma * A + wd * B) * c + (-sigma * B - wd * A) * s)
    af = -2 * sigma * vf - (sigma**2 + wd**2) * zf
    return zs + zf, vs + vf, acs + af, abs(Z)


def simpson_rms(p: np.ndarray, T: float) -> float:
    """RMS over [0, T] of samples on an even grid (odd count) by composite Simpson."""
    h = T / (p.size - 1)
    q = p * p
    return math.sqrt(h / 3 * (q[0] + q[-1] + 4 * q[1:-1:2].sum() + 2 * q[2:-1:2].sum()) / T)


# ----------------------------------------------------------------------------- by hand
def test_one_mass_oscillator_matches_the_hand_solution():
    f, T = 12.0, 6.0
    ds = simulate(oscillator(), f, T, force=F_OSC, tool_mass=MN_OSC)
    t = np.linspace(0.0, T, 600_001)
    z, v, a, absZ = hand_response(f, t)
    M = M_OSC + MN_OSC
    window = {"inertia": simpson_rms(M * a * v, T), "loss": simpson_rms(C_OSC * v * v, T),
              "elasticity": simpson_rms(K_OSC * z * v, T)}
    w = 2 * math.pi * f
    steady = {"inertia": M * w**3 * absZ**2 / math.sqrt(8), "loss": C_OSC * w**2 * absZ**2 * math.sqrt(3 / 8),
              "elasticity": K_OSC * w * absZ**2 / math.sqrt(8)}
    for k in KINDS:
        assert float(ds[k].squeeze()) == pytest.approx(window[k], rel=1e-8), k
        assert float(ds[f"{k}_late"].squeeze()) == pytest.approx(steady[k], rel=1e-8), k
    assert float(ds.late_start.squeeze()) == pytest.approx(T - math.floor((T - 3.0) * f) / f)  # 30 / sigma = 3 s
    assert float(ds.transient_left.squeeze()) < 1e-13


def test_series_running_rms_ends_at_the_window_value_and_follows_the_hand_solution():
    f, T = 12.0, 4.0
    ds = simulate(oscillator(), f, T, force=F_OSC, tool_mass=MN_OSC, series=np.linspace(0.0, T, 401))
    assert ds.time.size == 401
    assert float(ds.elasticity_t.isel(time=0).squeeze()) == 0.0
    for k in KINDS:
        end = float(ds[f"{k}_rms_t"].isel(time=-1).squeeze())
        assert end == pytest.approx(float(ds[k].squeeze()), rel=1e-10)
    z, v, _, _ = hand_response(f, ds.time.values)
    np.testing.assert_allclose(ds.displacement_t.squeeze().values, z, rtol=0, atol=1e-8 * np.abs(z).max())
    np.testing.assert_allclose(ds.loss_t.squeeze().values, C_OSC * v * v, rtol=0,
                               atol=1e-8 * (C_OSC * v * v).max())


# ----------------------------------------------------------------------------- catalog, quick cross-check
@pytest.fixture(scope="module")
def quick():
    return crosscheck(quick=True, progress=False)


def test_quick_crosscheck_of_catalog_cases_passes(quick):
    assert set(quick.numeric) == {"tight", "paper"}
    assert quick.numeric["tight"].attrs["cases"] == 4 and quick.duration == QUICK["duration"]
    assert quick.passed, quick.failures()
    # far inside the tolerances: a regression in the solver or the closed forms shows here first
    assert quick.worst("tight", "window") < 1e-8
    assert quick.worst("tight", "steady") < 1e-8
    # the paper's settings move the numbers visibly, but by percent, not by factors
    assert 1e-5 < quick.worst("paper", "window") < 0.05
    assert float(quick.differences.window_share.sel(settings="paper").max()) < 0.01


def test_crosscheck_shows_the_startup_transient_and_table5(quick):
    d = quick.differences
    # starting from rest raises the 20 s RMS far above the steady state at the far points
    assert float(d.transient_max.sel(kind="elasticity").max()) > 1.0
    t5 = d.table5.sel(variant="dong2007-v1")
    np.testing.assert_allclose(t5.sel(source="window (tight)"), t5.sel(source="window (closed)"), rtol=1e-8)
    assert float(abs(t5.sel(source="window (closed)") - t5.sel(source="steady (closed)")).max()) > 1.0


def test_failures_are_reported_when_a_difference_exceeds_its_tolerance(quick):
    import dataclasses

    strict = dataclasses.replace(quick, tolerances={"window": 1e-16, "steady": 1e-16})
    assert not strict.passed
    assert any(line.startswith("tight window: ") for line in strict.failures())


def test_report_is_written_with_tables_and_figure(quick, tmp_path):
    paths = write_report(quick, tmp_path, command="pytest")
    assert [p.name for p in paths] == [REPORT_NAME, FIGURE_NAME]
    text = (tmp_path / REPORT_NAME).read_text()
    assert "## Result: PASS" in text and "pytest" in text
    for table in tables(quick).values():
        assert table in text
    assert f"![start-up transient]({FIGURE_NAME})" in text
    assert (tmp_path / FIGURE_NAME).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    variant, frequency, point = quick.figure_case()
    assert variant in QUICK["variants"] and frequency in QUICK["frequency"] and point >= 1
    assert len(summary(quick)) == 4


# ----------------------------------------------------------------------------- random models
def random_models(seed: int, count: int) -> list[Model]:
    """Seeded passive networks of 1-4 points, damped enough to settle within a few seconds."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        n = int(rng.integers(1, 5))
        ids = [f"p{i + 1}" for i in range(n)]
        points = tuple(Point(p, p, float(10 ** rng.uniform(-1.3, 0.7))) for p in ids)
        elements = [Element((str(rng.choice(["ground", *ids[:i]])), p), k=float(10 ** rng.uniform(3, 5)),
                            c=float(10 ** rng.uniform(1, 2.5))) for i, p in enumerate(ids)]
        if n > 1 and rng.random() < 0.5:
            elements.append(Element(("ground", ids[-1]), k=float(10 ** rng.uniform(3, 4.5)),
                                    c=float(10 ** rng.uniform(1, 2)), name="extra"))
        model = Model(name=f"random {len(out)}", id=f"random-{seed}-{len(out)}", drive=str(rng.choice(ids)),
                      points=points, elements=tuple(elements), tool_mass=0.0)
        M, C, K = model.matrices()
        lam = np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K),
                                                                             -np.linalg.solve(M, C)]]))
        if -lam.real.max() >= 6.0 and np.abs(lam).max() <= 2500.0:   # settles in 5 s, not stiff
            out.append(model)
    return out


def test_random_models_agree_with_the_closed_forms():
    models = random_models(seed=2015, count=4)
    check = crosscheck(models, [7.0, 45.0], 6.0, settings=["tight"], tool_mass=0.0, series=False,
                       progress=False)
    assert check.passed, check.failures()
    assert check.worst("tight", "window") < 1e-8
    assert float(check.numeric["tight"].transient_left.max()) < 1e-12


def test_batched_and_separate_integration_agree():
    models = [oscillator(), oscillator(id="stiff", k=2.0e4, c=40.0)]
    together = simulate(models, [9.0, 15.0], 4.0, tool_mass=MN_OSC)
    alone = simulate(models, [9.0, 15.0], 4.0, tool_mass=MN_OSC,
                     settings=Settings("alone", "DOP853", rtol=1e-10, atol=1e-10, batch=False))
    assert together.attrs["batches"] == 1 and alone.attrs["batches"] == 4
    for k in (*KINDS, "total", "total_late"):
        np.testing.assert_allclose(together[k], alone[k], rtol=1e-8)


# ----------------------------------------------------------------------------- independence, errors, CLI
def test_simulation_never_calls_the_closed_forms(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("validation.simulate called a closed form")

    for module, name in [("harmonic.engine.steady", "displacement"), ("harmonic.engine.window", "window_powers"),
                         ("harmonic.engine.window", "exponential_sums"), ("harmonic.engine.products", "steady_powers"),
                         ("harmonic.sweep", "_powers"), ("harmonic", "sweep")]:
        mod = importlib.import_module(module) if module != "harmonic" else harmonic
        monkeypatch.setattr(mod, name, forbidden)
    monkeypatch.setattr(sys.modules["harmonic.sweep"], "sweep", forbidden)
    ds = simulate(oscillator(), 10.0, 4.0, tool_mass=MN_OSC)
    assert np.isfinite(ds.total.values).all() and float(ds.total.squeeze()) > 0


@pytest.mark.parametrize("call, field", [
    (lambda: simulate("iso10068-z", 16.0, 0.0), "duration"),
    (lambda: simulate("iso10068-z", -16.0, 1.0), "frequency"),
    (lambda: simulate("iso10068-z", 16.0, 1.0, force=float("nan")), "force"),
    (lambda: simulate("iso10068-z", 16.0, 1.0, settings="fast"), "settings"),
    (lambda: simulate("iso10068-z", 16.0, 1.0, series=[0.0, 2.0]), "series"),
    (lambda: simulate("no-such-model", 16.0, 1.0), "no-such-model"),
    (lambda: simulate(oscillator(c=0.0), 16.0, 1.0), "undamped"),
    (lambda: Settings("x", "Euler", rtol=1e-6, atol=1e-6), "settings.method"),
    (lambda: Settings("x", "RK45", rtol=0.0, atol=1e-6), "settings.rtol"),
    (lambda: crosscheck(settings=[], quick=True), "settings"),
])
def test_bad_input_raises_a_one_line_harmonic_error(call, field):
    with pytest.raises(HarmonicError) as err:
        call()
    assert field in str(err.value) and "\n" not in str(err.value)


def test_relative_difference_handles_zero_and_nan():
    out = relative_difference([2.0, 0.0, 1.0, np.nan], [1.0, 0.0, 0.0, 1.0])
    assert out[0] == 1.0 and out[1] == 0.0 and np.isinf(out[2]) and np.isnan(out[3])


def test_cli_runs_a_model_file_and_writes_the_report(tmp_path, capsys):
    model = tmp_path / "osc.toml"
    model.write_text(f'name = "oscillator"\ndrive = "z1"\n[points.z1]\nlabel = "mass"\nmass = {M_OSC}\n'
                     f'[[elements]]\nbetween = ["ground", "z1"]\nk = {K_OSC}\nc = {C_OSC}\n')
    out = tmp_path / "rep"
    code = main(["--variants", str(model), "--frequencies", "10", "--duration", "4", "--settings", "tight",
                 "--tool-mass", str(MN_OSC), "--out", str(out), "--no-progress"])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "PASS" in printed and "| osc 10 Hz |" in printed
    assert (out / REPORT_NAME).exists() and (out / FIGURE_NAME).exists()


@pytest.mark.parametrize("argv", [["--duration", "0"], ["--settings", "fast", "--quick"],
                                  ["--variants", "missing.toml", "--quick"], ["--frequencies", "x"],
                                  ["--bogus"]])
def test_cli_user_errors_exit_2_with_one_line(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("harmonic: error:") and "\n" not in err


def test_cli_help_lists_examples(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "usage: harmonic validate" in text and "examples:" in text and "--quick" in text


def test_tight_settings_are_documented():
    assert (TIGHT.method, TIGHT.rtol, TIGHT.batch) == ("DOP853", 1e-10, True)
    assert TOLERANCES == {"window": 1e-5, "steady": 1e-6}


@pytest.mark.parametrize("name", ["validation", "validation.simulate", "validation.crosscheck",
                                  "validation.report", "validation.cli"])
def test_docstring_examples_run(name):
    module = sys.modules.get(name) or importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
