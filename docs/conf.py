"""Sphinx configuration of the harmonic documentation.

Build (warnings are errors)::

    pip install -e ".[docs]"
    sphinx-build -W -b html docs docs/_build

The API reference is generated from the docstrings: ``_ext/harmonic_docs.py``
writes ``api/modules.rst`` and ``api/namespace.rst`` from the package itself
(``harmonic.__all__`` and the public modules that exist), and autosummary writes
one page per public function, class and constant. The gallery is built by
sphinx-gallery from ``examples/plot_*.py``; the command reference runs each
command's ``--help``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

import harmonic  # noqa: E402
import harmonic_docs  # noqa: E402

project = "harmonic"
author = "harmonic developers"
copyright = "harmonic developers"
release = harmonic.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "harmonic_docs",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "**/README.rst", "Thumbs.db", ".DS_Store"]
root_doc = "index"

# --- the API reference ---------------------------------------------------------------------------
harmonic_docs.write_api_pages(HERE / "api")      # api/modules.rst, api/namespace.rst (generated)
autosummary_generate = True
autosummary_ignore_module_all = False            # a module's members are its __all__
autosummary_imported_members = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"                       # the numpydoc sections say the types
add_module_names = False

# numpydoc renders the docstrings; it does not validate their style here (the
# doctests run under pytest, and the docstrings are read by help() as well).
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()
numpydoc_xref_param_type = False

# --- the gallery ---------------------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": ["examples"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"__init__\.py",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "show_memory": False,
    "min_reported_time": 0,
}

# --- HTML ----------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"harmonic {release}"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_show_sourcelink = False
html_copy_source = False

# Feature tags: pages say plainly what is not in this version of the package.
for _name in ("Recording", "weight", "exposure", "fit", "with_glove", "glove_transmissibility"):
    if hasattr(harmonic, _name):
        tags.add(f"have_{_name.lower()}")  # noqa: F821 (tags is given by Sphinx)
