"""harmonic plot draws every file harmonic writes; the body's power leads the figures of responses and respond."""

from __future__ import annotations

import numpy as np
import pytest

import harmonic
from harmonic import io
from harmonic.cli import main
from harmonic.excitation import Sine

FIGURES = ["elasticity.png", "inertia.png", "loss.png", "shares.png", "total.png"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("files")
    f = np.geomspace(5, 500, 15)
    study = harmonic.study("iso10068-z", f, vary={"tool_mass": [2.0, 6.0]})
    mc = harmonic.montecarlo("iso10068-z", f, samples=3, seed=1)
    return {"study": io.write(study, d / "study.nc"), "montecarlo": io.write(mc, d / "mc.nc")}


@pytest.mark.parametrize("kind, select", [("study", []), ("study", ["--select", "tool_mass=6"]),
                                          ("montecarlo", ["--select", "sample=2"])])
def test_plot_draws_study_and_montecarlo_files(files, tmp_path, capsys, kind, select):
    out = tmp_path / "figs"
    assert main(["plot", str(files[kind]), "--out", str(out), "-q", *select]) == 0
    assert sorted(p.name for p in out.iterdir()) == FIGURES
    said = capsys.readouterr().out
    assert ("drawn at tool_mass = 2.0 (first of 2" in said) == (not select)


def test_a_montecarlo_file_draws_its_distribution(files, tmp_path, capsys):
    assert main(["plot", str(files["montecarlo"]), "--out", str(tmp_path / "q"), "-q"]) == 0
    assert [p.name for p in (tmp_path / "q").iterdir()] == ["total-quantiles.png"]


def test_select_names_the_dims_and_values(files, capsys):
    assert main(["plot", str(files["study"]), "--select", "tool_mass=3"]) == 2
    assert "--select: tool_mass has no value '3' (values: 2, 6)" in capsys.readouterr().err


def test_power_figures_lead(tmp_path):
    from harmonic.plot.respond import figures_of_respond, plot_absorbed
    from harmonic.plot.responses import figures_of_responses, plot_input_power

    r = harmonic.responses("dong2007-v2", np.geomspace(5, 500, 20))
    assert [p.name for p in figures_of_responses(r, tmp_path)][:2] == ["power.png", "transmissibility.png"]
    ax = plot_input_power(r)
    y = {line.get_label(): line.get_ydata() for line in ax.get_lines()}
    absorbed = sum(y[f"dong2007-v2: absorbed, {s}"] for s in harmonic.model.SEGMENTS)
    np.testing.assert_allclose(absorbed, y["dong2007-v2: input"], rtol=1e-12)     # the segments add up to the input
    s = harmonic.respond("dong2007-v2", Sine(30.0, 200.0))
    assert figures_of_respond(s, tmp_path / "r" if (tmp_path / "r").mkdir() is None else None)[0].name == "power.png"
    ax = plot_absorbed(s)
    heights = sorted(round(p.get_height(), 12) for p in ax.patches)
    np.testing.assert_allclose(sorted(s.absorbed_segment.values.ravel().round(12)), heights, rtol=1e-12)
