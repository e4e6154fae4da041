"""The data contract: the same name for the same thing in every result kind, and old files upgraded on read."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import harmonic
from harmonic import contract, io
from harmonic.errors import HarmonicError
from harmonic.excitation import Sine

DATA = Path(__file__).parent / "data"
VARIANTS = ["iso10068-z", "dong2007-v2"]


@pytest.fixture(scope="module")
def results():
    """One result of every kind over the same variants, 16 Hz, 200 N peak, 6 kg."""
    return {
        "sweep": harmonic.sweep(VARIANTS, [16.0]),
        "responses": harmonic.responses(VARIANTS, [16.0]),
        "respond": harmonic.respond(VARIANTS, Sine(16.0, 200.0)),
        "study": harmonic.study(VARIANTS, [16.0], vary={"tool_mass": [2.0, 6.0]}),
        "montecarlo": harmonic.montecarlo(VARIANTS, [16.0], samples=4, seed=1),
        "sensitivity": harmonic.sensitivity(VARIANTS, [16.0]),
        "compare": harmonic.compare(harmonic.sweep(VARIANTS, [16.0])),
    }


def test_every_result_kind_passes_the_contract(results):
    for kind, ds in results.items():
        contract.check(ds, name=kind)
        assert ds.attrs["kind"] == kind


def test_the_shared_names_mean_the_same_in_every_kind(results):
    point_kinds = [k for k, ds in results.items() if "point_segment" in ds.coords]
    assert {"sweep", "responses", "respond", "study", "montecarlo"} <= set(point_kinds)
    ref = results["sweep"]
    for kind in point_kinds:
        ds = results[kind]
        for name in ("point_name", "point_id", "point_segment"):
            if name in ds.coords:
                xr.testing.assert_equal(ds[name].reset_coords(drop=True), ref[name].reset_coords(drop=True))
    for kind, ds in results.items():
        if "segment" in ds.dims:          # the segment dimension is labelled by the segment names
            assert list(ds.indexes["segment"]) == list(harmonic.model.SEGMENTS), kind
        for dim in ("variant", "point", "element", "excitation"):
            if dim in ds.dims:
                assert dim in ds.indexes, (kind, dim)
        assert "tool_mass" in ds.dims or ds.attrs["tool_mass_units"] == "kg", kind
        assert "excitation_description" in ds.attrs, kind


def test_absorbed_segment_selects_by_name_alike_in_responses_and_respond(results):
    a = results["responses"].absorbed_segment.sel(segment="hand-tool", frequency=16.0)
    b = results["respond"].absorbed_segment.sel(segment="hand-tool").squeeze(("excitation", "frequency"), drop=True)
    np.testing.assert_allclose(b.values, a.values, rtol=1e-12)


def test_merge_of_a_sweep_and_a_responses_result_keeps_both_segments(results):
    sweep, resp = results["sweep"], results["responses"]
    merged = xr.merge([sweep[["share"]], resp[["absorbed_segment"]]], compat="no_conflicts", combine_attrs="drop")
    assert merged.point_segment.dims == ("variant", "point") and merged.segment.dims == ("segment",)
    xr.testing.assert_equal(merged.point_segment, sweep.point_segment)


def test_the_old_names_are_refused_by_check(results):
    old = results["respond"].rename_vars(point_segment="x").rename_vars(segment="segment_name", x="segment")
    with pytest.raises(HarmonicError, match="'segment' must be the index of the segment dimension"):
        contract.check(old)
    xr.testing.assert_identical(contract.upgrade(old.copy()), results["respond"])


@pytest.mark.parametrize("kind", ["sweep", "responses", "respond"])
def test_read_upgrades_a_file_written_before_the_contract(kind, results):
    ds = io.read(DATA / f"old-{kind}.nc")
    contract.check(ds, name=kind)
    assert ds.attrs["kind"] == kind and "segment_name" not in ds.variables
    assert list(ds.point_segment.values[0]) == ["shoulder-arm", "elbow-forearm-wrist", "hand-tool"]
    new = results[kind].sel(variant=["iso10068-z"])
    if kind != "sweep":
        assert list(ds.segment.values) == list(harmonic.model.SEGMENTS)
        got = ds.absorbed_segment.sel(segment="hand-tool")
        np.testing.assert_allclose(got.values.ravel(), new.absorbed_segment.sel(segment="hand-tool").values.ravel(),
                                   rtol=1e-12)
    else:
        assert ds.attrs["excitation_description"] == new.attrs["excitation_description"]
        np.testing.assert_allclose(harmonic.compare(ds).segment_share.values,
                                   harmonic.compare(new).segment_share.values, rtol=1e-12)


def test_every_result_kind_has_the_same_csv_columns(results, tmp_path):
    import csv

    for kind in ("sweep", "responses", "respond"):
        path = io.write(results[kind], tmp_path / f"{kind}.csv")
        with open(path, newline="") as handle:
            rows = list(csv.DictReader(handle))
        assert list(rows[0]) == list(io.CSV_COLUMNS)
        assert {r["frequency_Hz"] for r in rows} == {"16.0"} and {r["tool_mass_kg"] for r in rows} == {"6.0"}
        assert all(r["units"] for r in rows) and {r["result"] for r in rows} == {kind}
