"""The documentation's sources: links from the code into the user guide, and the gallery's scripts.

The site itself is built by ``sphinx-build -W -b html docs docs/_build`` (warnings are
errors); these checks are the cheap part of it that the test suite can afford.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SOURCES = sorted([*(ROOT / "harmonic").rglob("*.py"), *(ROOT / "validation").rglob("*.py")])
DOC_ROLE = re.compile(r":doc:`(?:[^`<]*<)?(/[^`>]+)>?`")


def test_every_guide_page_the_code_cites_exists():
    """A docstring's ``:doc:`/guide/x``` names a page of docs/ (a renamed page breaks the link)."""
    cited = {(path.relative_to(ROOT), target) for path in SOURCES
             for target in DOC_ROLE.findall(path.read_text(encoding="utf-8"))}
    missing = [f"{path}: {target}" for path, target in sorted(cited)
               if not (DOCS / f"{target.lstrip('/')}.rst").is_file()]
    assert not missing, missing


def test_the_code_does_not_cite_a_design_file():
    """Users have the docs, not the project's design notes: docstrings cite the user guide."""
    found = [f"{p.relative_to(ROOT)}:{i}" for p in SOURCES
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if "DESIGN" in line]
    assert not found, found


@pytest.mark.parametrize("script", sorted((DOCS / "examples").glob("plot_*.py")), ids=lambda p: p.name)
def test_gallery_scripts_have_a_title_and_parse(script):
    """sphinx-gallery needs a module docstring whose first lines are a reST title."""
    tree = ast.parse(script.read_text(encoding="utf-8"))
    doc = ast.get_docstring(tree)
    assert doc, f"{script.name}: no docstring"
    title, underline = doc.strip().splitlines()[:2]
    assert set(underline) == {"="} and len(underline) >= len(title), f"{script.name}: the title is not underlined"
