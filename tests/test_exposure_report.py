"""The exposure report: the generator's numbers are harmonic.exposure's, and the committed report is the code's."""

import re
from pathlib import Path

import numpy as np
import pytest
from reportcheck import assert_numbers_match, committed_block

import harmonic
from harmonic.reports import exposure as report
from harmonic.synthetic import grinder, rotary_hammer

COMMITTED = Path(__file__).resolve().parents[1] / "reports" / "exposure.md"
NUMBER = r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"


def _close(cell: str, value: float) -> bool:
    """``cell`` prints ``value``: within half a unit of its last printed digit, plus 1e-12 relative (round-off)."""
    text = re.fullmatch(rf"\**({NUMBER})\**(?: (min|h))?", cell.strip()).group(1)
    mantissa, _, exponent = text.lower().partition("e")
    digits = len(mantissa.partition(".")[2])
    unit = 10.0 ** (int(exponent or 0) - digits)
    return abs(float(text) - value) <= 0.5 * unit * (1 + 1e-9) + 1e-12 * abs(value)


def _rows(text: str, first: str) -> list[list[str]]:
    return [[c.strip() for c in line.split("|")[1:-1]] for line in text.splitlines() if line.startswith(f"| {first}")]


def test_the_generator_writes_the_exposure_of_its_own_recordings(tmp_path, capsys):
    assert report.main(["--out", str(tmp_path), "--quick", "--seconds", "1"]) == 0
    md = tmp_path / "exposure.md"
    assert capsys.readouterr().out.strip() == f"wrote {md}"
    text = md.read_text(encoding="utf-8")
    assert "periodic 1-s tri-axial records" in text and "a 1 Hz hand sway" in text
    for rel in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
        assert (tmp_path / rel).read_bytes()[:4] == b"\x89PNG"
    recs = [rotary_hammer(seconds=1.0), grinder(seconds=1.0)]
    ds = harmonic.exposure(recs, durations=list(report.TASKS.values()))
    for i, r in enumerate(recs):
        one = ds.isel(task=i)
        (row,) = [x for x in _rows(text, f"{r.name} | ") if len(x) == 10]          # the exposure table
        want = [float(one.duration), *one.a_hw.values, float(one.a_hv), float(one.partial_A8), float(one.points),
                float(one.time_to_action) * 60, float(one.time_to_limit)]
        assert len(row) == 1 + len(want) and row[0] == r.name
        assert all(_close(c, v) for c, v in zip(row[1:], want)), (row, want)
        impulsive = [x[1:] for x in _rows(text, f"{r.name} | ") if len(x) == 7 and " / " in x[2]]
        assert [x[0] for x in impulsive] == list(r.axes)
        for axis, *cells in impulsive:
            a = one.sel(axis=axis)
            for cell, name in zip(cells, ("peak", "crest_factor", "kurtosis", "rmq", "rmq8")):
                u, w = cell.split(" / ")
                assert _close(u, float(a[name].sel(weighting="unweighted"))), (axis, name, cell)
                assert _close(w, float(a[name].sel(weighting="Wh"))), (axis, name, cell)
    a8 = re.search(rf"A\(8\) = ({NUMBER}) m/s\^2: (.+?)\*\*.*?; ({NUMBER}) exposure points.*?= ({NUMBER}) years", text)
    assert _close(a8.group(1), float(ds.A8)) and a8.group(2) == ds.attrs["verdict"]
    assert _close(a8.group(3), float(ds.points_total)) and _close(a8.group(4), float(ds.years_to_blanching))
    # the time-domain check was run (quick: one case) and agrees
    td = [r for r in _rows(text, "rotary hammer (synthetic) | z | iso10068-z")]
    assert len(td) == 1 and float(td[0][5]) < 1e-9 and _close(td[0][3], float(td[0][4]))


@pytest.mark.portable
def test_committed_exposure_report_matches_the_code():
    """Number by number: each cell to one unit of its last printed digit (tests/reportcheck.py says why).

    Everything down to the Welch coverage line is recomputed (:func:`tables`);
    the time-stepping table below it is checked against the closed form on its
    respond column (6 digits) and for its own agreement (<= 1e-9 per element).
    """
    text = COMMITTED.read_text(encoding="utf-8")
    fresh = report.tables()
    assert_numbers_match(committed_block(text, fresh), fresh,
                         name="reports/exposure.md (python -m harmonic.reports.exposure)")
    rows = [r for r in _rows(text, "") if len(r) == 7 and r[2].startswith("iso10068-")]
    assert len(rows) == 6
    make = {"rotary hammer (synthetic)": rotary_hammer, "grinder (synthetic)": grinder}
    for name, axis, model, ours, stepped, diff, _ in rows:
        one = make[name](seconds=1.0, rate=4096.0).select(axis)
        now = float(harmonic.respond(model, one, as_="periodic", fmax=200.0).input_power.item())
        assert float(ours) == pytest.approx(now, rel=1e-5)      # printed to 6 significant digits
        assert float(stepped) == pytest.approx(float(ours), rel=1e-5) and float(diff) <= 1e-9
    assert np.isfinite(float(re.search(rf"Computed in ({NUMBER}) s", text).group(1)))
