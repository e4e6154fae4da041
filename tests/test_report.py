"""The committed paper reproduction report matches the numbers the code computes now."""

import re
from pathlib import Path

import numpy as np
import pytest
from reportcheck import assert_numbers_match, committed_block

import harmonic
from harmonic.reports import paper as report

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "reports" / report.REPORT_NAME


@pytest.fixture(scope="module")
def tables():
    return report.tables()


@pytest.fixture(scope="module")
def text():
    if not COMMITTED.exists():
        pytest.fail(f"{COMMITTED} is missing: run 'harmonic reproduce --out reports/'")
    return COMMITTED.read_text(encoding="utf-8")


@pytest.mark.portable
@pytest.mark.parametrize("name", ["table4", "table5", "ranges", "iso_shares"])
def test_committed_tables_match_the_code(tables, text, name):
    """Number by number: each cell to one unit of its last printed digit (tests/reportcheck.py says why)."""
    assert_numbers_match(committed_block(text, tables[name]), tables[name],
                         name=f"{name} in {COMMITTED.name} ('harmonic reproduce --out reports/')")


def test_committed_figures_exist(text):
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(images) == 6
    for rel in images:
        assert (COMMITTED.parent / rel).read_bytes()[:4] == b"\x89PNG"


def test_table5_window_within_one_point_and_steady_not(tables):
    rows = [r.split("|")[1:-1] for r in tables["table5"].splitlines()[2:]]
    for i in range(0, len(rows), 3):
        paper, window, steady = (np.array([float(x) for x in r[2:]]) for r in rows[i:i + 3])
        assert np.all(np.abs(window - paper) <= 1.0)
        assert np.any(np.abs(steady - paper) > 1.0)


def test_table4_cells_agree_with_the_paper(tables):
    for row in tables["table4"].splitlines()[2:]:
        for cell in row.split("|")[2:-1]:
            if "/" in cell:
                paper, ours = cell.split("/")
                assert paper.strip() == ours.strip()


def test_paper_numbers_are_not_inputs(monkeypatch):
    # changing the paper's printed values changes the "paper" cells only, never ours
    before = report.tables()
    monkeypatch.setitem(report.PAPER_TABLE5, "dong2007-v2", (0.0, 0.0, 0.0, 0.0))
    after = report.tables()
    old, new = before["table5"].splitlines(), after["table5"].splitlines()
    changed = [i for i, (a, b) in enumerate(zip(old, new)) if a != b]
    assert changed == [2] and "| paper | 0 | 0 | 0 | 0 |" in new[2]


def test_ranges_are_computed_over_the_four_frequencies():
    c = harmonic.compare(harmonic.sweep("all", [16, 30, 60, 90], window=300.0))
    lo, hi = report._range(c, ("increase", "loss"), report.PAPER[1:])
    x = np.abs(c.ip.sel(kind="loss").values[1:] - 100)
    assert (lo, hi) == (x.min(), x.max())


def test_render_fills_in_the_numbers(tables):
    figures = {k: f"figures/{k}.png" for k in ("fig3", "fig4", "fig5", "dense_total", "dense_kinds",
                                                "dense_shares")}
    iso90 = {m: {"shoulder-arm": 1.0, "elbow-forearm-wrist": 2.0, "hand-tool": 97.0} for m in ("window", "steady")}
    md = report.render(tables, figures, gaps={"window": 0.63, "steady": 22.6}, dense_points=7, peaks="p",
                       iso90=iso90, inertia_lo=0.08, iso_gap=14.0, iso_gap_f=40.0, transient="t")
    assert "within 0.63 percentage points" in md and "7 log-spaced" in md
    assert "{" not in md.replace("{}", "")  # no unfilled placeholders
