"""Figures: each function returns labelled Axes; dense sweeps mark the ISO range; PNG files are written."""

import numpy as np
import pytest

import harmonic
from harmonic import plot
from harmonic.errors import HarmonicError


@pytest.fixture(autouse=True)
def _close():
    yield
    plot.pyplot().close("all")


@pytest.fixture(scope="module")
def dense():
    return harmonic.sweep("all", np.geomspace(1, 1000, 40))


@pytest.fixture(scope="module")
def cmp():
    return harmonic.compare(harmonic.sweep("all", [16, 30, 60, 90], window=300.0))


def _iso_marked(ax):
    return any("ISO 10068" in str(a.get_label()) for a in (*ax.patches, *ax.lines))


@pytest.mark.parametrize("kind", ["inertia", "loss", "elasticity", "total"])
def test_spectrum_per_variant_is_log_log_and_labelled(dense, kind):
    ax = plot.plot_spectrum(dense, kind)
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert ax.get_xlabel() == "Excitation frequency f [Hz]"
    assert ax.get_ylabel().endswith("[W]") and kind in ax.get_ylabel()
    assert len(ax.get_lines()) == 5
    assert not _iso_marked(ax)              # the ISO range belongs to the ISO models only, not to Dong's
    # the curve is the sum over the points
    y = ax.get_lines()[1].get_ydata()
    per_point = dense.inertia + dense.loss + dense.elasticity if kind == "total" else dense[kind]
    np.testing.assert_allclose(y, per_point.sel(variant="dong2007-v1").sum("point").values)


def test_spectrum_per_point_skips_missing_points(dense):
    ax = plot.plot_spectrum(dense, "loss", variant="iso10068-z")
    assert [line.get_label() for line in ax.get_lines()] == ["z1: Arm-shoulder", "z2: Forearm-elbow", "z3: Tool-hand"]


def test_few_frequencies_are_markers_on_a_log_axis():
    ds = harmonic.sweep("all", [16, 30, 60, 90])
    ax = plot.plot_total(ds)
    assert ax.get_xscale() == "log"
    assert [t.get_text() for t in ax.get_xticklabels()] == ["16", "30", "60", "90"]
    assert all(line.get_linestyle() == "None" for line in ax.get_lines())        # nothing interpolated
    assert len({line.get_marker() for line in ax.get_lines()}) == 5
    ax = plot.plot_shares(ds, "dong2007-v1")
    assert len(ax.collections) == 0 and all(line.get_linestyle() == "None" for line in ax.get_lines())
    np.testing.assert_array_equal(ax.get_lines()[3].get_ydata(), ds.share.sel(variant="dong2007-v1", point=4))


def test_overlapping_points_get_distinct_styles(dense):
    ax = plot.plot_spectrum(dense, "elasticity", variant="dong2007-v2")
    styles = [(line.get_linestyle(), line.get_marker()) for line in ax.get_lines()]
    assert len(set(styles)) == 4                 # Dong's z3 and z4 lie on top of each other above 10 Hz


def test_power_axes_show_the_useful_range(dense):
    for ax in (plot.plot_spectrum(dense, "elasticity", variant="dong2007-v1"), plot.plot_total(dense)):
        lo, hi = ax.get_ylim()
        assert 1e7 < hi / lo <= 2e8 or hi / lo < 1e7                # at most DECADES decades, not 18
        top = max(np.nanmax(line.get_ydata()) for line in ax.get_lines())
        assert lo < top < hi


def test_iso_range_only_on_iso_panels(dense):
    assert _iso_marked(plot.plot_spectrum(dense, "loss", variant="iso10068-z"))
    assert not _iso_marked(plot.plot_spectrum(dense, "loss", variant="dong2007-v1"))
    assert _iso_marked(plot.plot_shares(dense, "iso10068-z"))
    assert not _iso_marked(plot.plot_shares(dense, "dong2007-v3"))
    assert _iso_marked(plot.plot_total(dense.sel(variant=["iso10068-z"])))
    assert not _iso_marked(plot.plot_total(dense))


def test_paper_frequencies_are_labelled():
    ax = plot.pyplot().subplots()[1]
    ax.set_xscale("log")
    ax.set_xlim(1, 1000)
    plot.mark_frequencies(ax, [16, 30, 60, 90])
    assert [t.get_text().strip() for t in ax.texts] == ["16 Hz", "30 Hz", "60 Hz", "90 Hz"]
    assert [line.get_label() for line in ax.get_lines()][0] == "the paper's frequencies"


def test_total_and_shares(dense):
    ax = plot.plot_total(dense)
    assert ax.get_ylabel() == "Total RMS power [W]"
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), dense.total.sel(variant="iso10068-z").values)
    ax = plot.plot_shares(dense, "dong2007-v1")
    assert ax.get_ylabel() == "Share of the total power [%]"
    assert not _iso_marked(ax)
    bands = [c for c in ax.collections if c.get_label() != "_minor grid"]     # the frequency axis' minor grid
    assert len(bands) == 4  # one stacked band per point


def test_iso_range_labelled_once():
    ax = plot.pyplot().subplots()[1]
    ax.set_xscale("log")
    ax.set_xlim(1, 1000)
    plot.mark_iso_range(ax)
    plot.mark_iso_range(ax)
    labels = [p.get_label() for p in ax.patches if p.get_label() and not p.get_label().startswith("_")]
    assert labels == ["outside ISO 10068 range (10-500 Hz)"]


def test_comparison_figures(cmp):
    ax = plot.plot_increase(cmp, "dong2007-v1")
    assert "IP - 100 [%]" in ax.get_ylabel()
    heights = [p.get_height() for p in ax.patches]
    assert len(heights) == 12
    np.testing.assert_allclose(heights[8:], cmp.ip.sel(kind="elasticity", variant="dong2007-v1").values - 100)
    ax = plot.plot_ig(cmp, paper={"dong2007-v2": [2, 47, 14, 2]})
    assert "IG - 100 [%]" in ax.get_ylabel()
    assert any(line.get_marker() == "D" for line in ax.get_lines())
    ax = plot.plot_segment_shares(cmp, 90.0)
    assert ax.get_ylabel() == "Share of the total power [%]"
    assert ax.get_xlabel() == "Model variant"


def test_bad_arguments_are_harmonic_errors(dense, cmp):
    with pytest.raises(HarmonicError, match="kind must be one of"):
        plot.plot_spectrum(dense, "kinetic")
    with pytest.raises(HarmonicError, match="variant 'v9' is not in the data"):
        plot.plot_shares(dense, "v9")
    with pytest.raises(HarmonicError, match="frequency 17"):
        plot.plot_segment_shares(cmp, 17)


def test_figures_of_sweep_writes_pngs(dense, tmp_path):
    paths = plot.figures_of_sweep(dense.isel(variant=[0, 2]), tmp_path)
    assert [p.name for p in paths] == ["total.png", "inertia.png", "loss.png", "elasticity.png", "shares.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
