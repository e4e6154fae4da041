"""Studies on the sweep's kernels: same numbers as the sweep, one-line errors, sized before they run."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

import harmonic
from harmonic import HarmonicError
from harmonic.engine import compiled
from harmonic.engine.products import KINDS
from harmonic.montecarlo import montecarlo
from harmonic.sensitivity import sensitivity
from harmonic.study import study

VARS = (*KINDS, "total", "share", "displacement")
UNDAMPED = harmonic.Model(name="undamped", id="undamped", drive="p1", points=(harmonic.Point("p1", "p1", 1.0),),
                          elements=(harmonic.Element(("ground", "p1"), k=(2 * np.pi) ** 2, c=0.0),), tool_mass=0.0)


@pytest.mark.parametrize("engine", ["numpy"] + (["numba"] if compiled.available() else []))
def test_study_on_each_kernel_equals_the_sweep_loop(engine, monkeypatch):
    """A 3 x 600 grid (chunks inside a parameter set) and a 40 x 3 Monte Carlo (sets across a chunk)."""
    monkeypatch.setenv("HARMONIC_ENGINE", engine)
    f = np.geomspace(1, 1000, 600)
    tm = np.array([2.0, 6.0, 11.0])
    ds = study(["iso10068-z", "dong2007-v3"], f, vary={"tool_mass": tm})
    for variant in ("iso10068-z", "dong2007-v3"):
        for i, t in enumerate(tm):
            ref = harmonic.sweep(variant, f, tool_mass=t).isel(variant=0)
            cell = ds.sel(variant=variant).isel(tool_mass=i)
            for var in VARS:
                a, b = cell[var].values, ref[var].values
                if a.ndim == 2:
                    n = harmonic.load(variant).n
                    assert np.isnan(a[:, n:]).all()
                    a, b = a[:, :n], b[:, :n]
                ok = ~np.isnan(b)
                assert np.array_equal(np.isnan(a), np.isnan(b)), var
                assert np.max(np.abs(a[ok] - b[ok]) / np.abs(b[ok])) <= 1e-12, (variant, t, var)
    mc = montecarlo("dong2007-v1", [16.0, 30.0, 90.0], samples=40, seed=4)
    model = harmonic.load("dong2007-v1")
    for s in (0, 17, 39):
        params = {p: float(model.parameters()[p] * mc.factor.sel(parameter=p).values[0, s])
                  for p in mc.parameter.values}
        ref = harmonic.sweep(model.with_parameters(**params), [16.0, 30.0, 90.0]).isel(variant=0)
        np.testing.assert_allclose(mc.total.values[0, s], ref.total.values, rtol=1e-12)
        np.testing.assert_allclose(mc.share.values[0, s], ref.share.values, rtol=1e-12)


def test_every_frequency_is_checked():
    with pytest.raises(HarmonicError, match=re.escape("frequency 1e+300 Hz: the response of 'iso10068-z' is not "
                                                      "finite")):
        study("all", [16.0, 1e300], vary={"force": 1.0})


@pytest.mark.parametrize("call", [
    lambda: study([UNDAMPED], [1.0], tool_mass=0.0, vary={"force": [1.0, 2.0]}),
    lambda: montecarlo([UNDAMPED], [1.0], samples=3, spread=0.0, seed=1, tool_mass=0.0),
    lambda: sensitivity([UNDAMPED], [1.0], tool_mass=0.0),
])
def test_undamped_resonance_is_a_one_line_error_everywhere(call):
    with pytest.raises(HarmonicError) as exc:
        call()
    text = str(exc.value)
    assert "'undamped'" in text and ("resonance" in text) and "\n" not in text


def test_underflowing_powers_give_exact_shares_not_nan():
    ds = harmonic.sweep("iso10068-z", [16.0], tool_mass=1e300)
    share = ds.share.values[0, 0, :3]
    assert np.isfinite(share).all() and abs(share.sum() - 100.0) < 1e-12
    # the shares are those of a large but representable tool mass scaled by the mass ratio (eq. 4.9):
    # at the body points ~ 1/m_tool, so 1e300 kg gives 1e-290 x those of 1e10 kg
    ref = harmonic.sweep("iso10068-z", [16.0], tool_mass=1e10).share.values[0, 0, :2]
    np.testing.assert_allclose(share[:2], ref * 1e-290, rtol=1e-6)
    st = study("iso10068-z", [16.0], vary={"tool_mass": [1e10, 1e300]})
    np.testing.assert_allclose(st.share.values[0, 1, 0, :3], share, rtol=1e-12)


def test_varied_tool_mass_and_force_are_not_in_the_attrs():
    ds = study("iso10068-z", [16.0], vary={"tool_mass": [2.0, 8.0], "force": [100.0, 200.0]})
    assert "tool_mass" not in ds.attrs and "force_amplitude" not in ds.attrs
    assert ds.tool_mass.values.tolist() == [2.0, 8.0]
    kept = study("iso10068-z", [16.0], vary={"z1.mass": [1.0, 2.0]}, tool_mass=4.0)
    assert kept.attrs["tool_mass"] == 4.0
    mc = montecarlo("iso10068-z", [16.0], samples=3, seed=1, parameters=["tool_mass", "z1.mass"])
    assert "tool_mass" not in mc.attrs


def test_study_is_sized_before_it_runs():
    with pytest.raises(HarmonicError, match=r"the study \(5 variants x .*\) needs .* of memory, .* available"):
        study("all", np.geomspace(1, 1000, 10_000), vary={"tool_mass": np.linspace(1, 12, 100_000)})


def _cli(*argv, **kw):
    return subprocess.run([sys.executable, "-m", "harmonic.cli.study", *argv], capture_output=True, text=True,
                          **kw)


def test_cli_refuses_a_huge_study_in_one_line(tmp_path):
    out = tmp_path / "st.nc"
    r = _cli("--variants", "all", "--vary", "tool_mass=1:12:100000", "--fmin", "1", "--fmax", "1000",
             "--points", "10000", "--workers", "2", "--chunk", "100", "--out", str(out), timeout=60)
    assert r.returncode == 2 and not out.exists()
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and re.match(r"harmonic: error: the study \(5 variants x 100000 parameter sets x 10000 "
                                        r"frequencies\) needs 2.24 TB of memory, .* available: fewer", lines[0])


def test_cli_nan_frequency_exits_2_without_a_file(tmp_path):
    out = tmp_path / "f.nc"
    r = _cli("--variants", "all", "--frequencies", "16", "1e300", "--vary", "force=1", "--out", str(out))
    assert r.returncode == 2 and not out.exists()
    assert r.stderr.strip().splitlines() == ["harmonic: error: frequency 1e+300 Hz: the response of 'iso10068-z' "
                                             "is not finite (an undamped resonance, or a frequency too high for "
                                             "double precision)"]


def test_cli_frequency_range_follows_the_sweep_convention(tmp_path):
    from harmonic import io
    from harmonic.cli.study import main

    out = tmp_path / "a.nc"
    assert main(["--variants", "iso10068-z", "--fmin", "2", "--fmax", "200", "--vary", "tool_mass=2,6",
                 "--out", str(out), "--quiet"]) == 0
    f = io.read(out).frequency.values
    np.testing.assert_allclose(f, np.geomspace(2, 200, 1000))          # log, 1000 points, as harmonic sweep
    assert main(["--variants", "iso10068-z", "--points", "5", "--linear", "--vary", "tool_mass=2,6",
                 "--out", str(out), "--quiet"]) == 0
    np.testing.assert_allclose(io.read(out).frequency.values, np.linspace(1, 1000, 5))
    with pytest.raises(HarmonicError, match="not both"):
        main(["--frequencies", "16", "--linear", "--quiet"])


def test_progress_bar_only_on_a_terminal(tmp_path):
    """Off a terminal (a pipe) nothing but the summary lines; --quiet prints nothing at all."""
    r = _cli("--variants", "iso10068-z", "--points", "50", "--vary", "tool_mass=1:12:40")
    assert r.returncode == 0 and r.stderr == ""
    r = _cli("--variants", "iso10068-z", "--points", "50", "--vary", "tool_mass=1:12:40", "--quiet")
    assert r.returncode == 0 and r.stderr == "" and r.stdout == ""
