"""Sphinx configuration of the scara-pin API documentation (built in CI with -W)."""

project = "scara-pin"
author = "the scara-pin developers"
extensions = ["sphinx.ext.autodoc", "sphinx.ext.napoleon"]
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_ivar = True
# |u| and friends are absolute values in the docstrings, not reST substitutions
rst_prolog = "\n".join(f".. |{t}| replace:: \\|{t}\\|" for t in (
    "u", "s", "theta", "sin t_e", "ubar_k+1 - ubar_k", "lambda", "e", "sin(elbow)"))
autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_default_options = {"members": True, "undoc-members": False}
html_theme = "alabaster"
exclude_patterns = ["_build"]
suppress_warnings = ["ref.python"]
