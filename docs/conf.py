"""Sphinx configuration of the mcepm documentation (``python -m sphinx -W -b html docs
docs/_build/html``; the ``docs`` extra installs what it needs).

Sphinx rather than MkDocs: the docstrings are numpy style (``sphinx.ext.napoleon`` reads them as
they are), myst-nb executes the tutorial notebook at every build (so the tutorial cannot rot), and
the derivation page is generated from the running code by a small extension (``_ext``).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

import mcepm  # noqa: E402  (the installed package documents itself)

project = "mcepm"
author = "the mcepm developers"
release = mcepm.__version__
version = release

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "derivation_page",
]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3

# The tutorial runs at build time, from scratch (a failing cell fails the build).
nb_execution_mode = "force"
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True

autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_typehints = "description"
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_ivar = True  # dataclass attributes once (autodoc documents the fields)

html_theme = "alabaster"
html_title = f"mcepm {release}"
html_static_path: list[str] = []
