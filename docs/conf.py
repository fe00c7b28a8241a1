"""Sphinx configuration of the crane_servo documentation site (`make docs` -> out/docs/).

Markdown pages (MyST), the Python API from the docstrings (autodoc + numpydoc), the C ABI and
the C++ classes from the headers (Doxygen + breathe), equations by MathJax. Built with -W:
a warning (a broken reference, an undocumented public name) fails the build.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

project = "crane_servo"
author = "the crane_servo authors"
copyright = "2026, the crane_servo authors"
try:
    from crane_servo import __version__ as release
except ImportError:  # the build then fails on the API pages with the reason
    release = "unknown"
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "breathe",
    "crane_servo_docs",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
# _generated/*.md are pieces the index and the C ABI page include, not pages of their own.
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store", "_generated/demo/**",
                    "_generated/*.md"]
templates_path: list[str] = []

# MyST: $...$ and $$...$$ math, ::: fences, anchors for headings down to ###.
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# Python API: every public name, numpydoc docstrings.
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"            # the numpydoc sections carry the types
autodoc_inherit_docstrings = True
autodoc_mock_imports: list[str] = []
numpydoc_show_class_members = False   # the class pages list members through autodoc
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = True

# C / C++: breathe_projects is set by crane_servo_docs after it has run Doxygen.
breathe_projects: dict[str, str] = {}
breathe_default_project = "crane_servo"
breathe_domain_by_extension = {"h": "c", "hpp": "cpp"}
breathe_default_members = ("members", "undoc-members")
breathe_show_include = True

# Warnings: a reference into the project that does not resolve is one (nitpicky), names
# from outside it (numpy, the standard library, ...) are not checked: no intersphinx here.
nitpicky = False
# breathe declares a C `typedef enum X {...} X;` twice (the enum and the typedef).
suppress_warnings = ["duplicate_declaration.c"]

# API objects are not entries of the page tables of contents: with them the navigation tree
# of every page carried every class and function of the package (half the build time).
toc_object_entries = False

# MathJax 2 from the site itself (Debian's libjs-mathjax, copied at build-finished by
# crane_servo_docs): the math renders without a network. Relative to _static.
mathjax_path = "mathjax/MathJax.js?config=TeX-AMS_CHTML-full"

html_theme = "furo"
html_title = f"crane_servo {release}"
html_static_path: list[str] = []
html_copy_source = False
