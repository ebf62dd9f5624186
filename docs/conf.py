"""Sphinx configuration of the scara-pin API documentation (built in CI with -W)."""

import re

project = "scara-pin"
author = "the scara-pin developers"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon"]
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_ivar = True
# |u| and friends are absolute values in the docstrings, not reST substitutions: every
# |...| pair within a docstring line is escaped before it is parsed.
_ABSOLUTE = re.compile(r"(?<![|\\])\|([^|`*\n]+?)\|(?!\|)")


def _escape_absolute_values(app, what, name, obj, options, lines):
    lines[:] = [_ABSOLUTE.sub(r"\\|\1\\|", line) for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _escape_absolute_values)


autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_default_options = {"members": True, "undoc-members": False}
html_theme = "alabaster"
exclude_patterns = ["_build"]
suppress_warnings = ["ref.python"]
