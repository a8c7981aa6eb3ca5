"""Sphinx configuration of vibring's documentation: the Markdown pages (MyST) and the core's
API from its numpydoc docstrings. Built in CI with warnings as errors:

    python -m sphinx -W --keep-going -b html docs docs/_build/html
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

project = "vibring"
author = "the vibring team"
extensions = ["sphinx.ext.autodoc", "numpydoc", "myst_parser"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "deploy", "examples"]
myst_heading_anchors = 3
numpydoc_show_class_members = False
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_mock_imports: list[str] = []
html_theme = "alabaster"
html_static_path: list[str] = []
suppress_warnings: list[str] = []
