"""The README stays a newcomer's page: short, and every path it names exists.

Its Python examples run as the README's doctest (``--doctest-glob=README.md``).
"""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TEXT = README.read_text(encoding="utf-8")

#: Markdown links ``[text](target)``.
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
#: Repository paths written as code, ``docs/guide/fit.rst`` or ``validation/``.
CODE_PATH = re.compile(r"`((?:docs|reports|tests|validation|harmonic|\.ci)/[^`\s]*)`")


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading (lower case, spaces to '-', punctuation dropped)."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_readme_is_at_most_300_lines():
    assert len(TEXT.splitlines()) <= 300


def test_every_link_into_the_repository_exists():
    targets = [t for t in LINK.findall(TEXT) if not re.match(r"[a-z]+:", t)]
    assert targets, "the README links into the docs and reports"
    anchors = {_anchor(h) for h in re.findall(r"^#+ (.*)$", TEXT, flags=re.M)}
    for target in targets:
        path, _, fragment = target.partition("#")
        if path:
            assert (ROOT / path).exists(), f"README links to {target!r}, which does not exist"
        elif fragment:
            assert fragment in anchors, f"README links to #{fragment}, which is no heading"


def test_every_repository_path_named_as_code_exists():
    paths = [p for p in CODE_PATH.findall(TEXT) if "_build" not in p]   # the docs build's output: made, not kept
    assert paths
    for path in paths:
        assert (ROOT / path).exists(), f"README names {path!r}, which does not exist"


def test_links_reach_every_guide_page_the_readme_promises():
    linked = {t.partition("#")[0] for t in LINK.findall(TEXT)}
    for page in ("models", "steady", "window", "biodynamics", "excitations", "exposure", "fitting",
                 "studies", "validation", "data", "files", "cli", "performance"):
        assert f"docs/guide/{page}.rst" in linked, page
