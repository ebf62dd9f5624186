"""Every public function and class documents every parameter (in the manner of
python-control's docstrings_test.py), and ``simulate`` has a Returns section."""

import inspect
import re

import pytest

import scara_pin as sp

PUBLIC = [getattr(sp, name) for name in sp.__all__
          if inspect.isfunction(getattr(sp, name)) or (
              inspect.isclass(getattr(sp, name))
              and not issubclass(getattr(sp, name), BaseException))]  # errors take a message


#: One name of an entry's head: ``name``, optionally with its unit ``name [N m]``, its
#: shape or default ``name (N, n)``, ``name ('rprr')``.
_NAME = (r"`{0,2}([A-Za-z_][A-Za-z0-9_]*)`{0,2}(?:\s*\[[^\]]*\])?"
         r"(?:\s*\((?:[^()]|\([^()]*\))*\))?(?:\s*\[[^\]]*\])?")
#: An entry: a head of one or more names, then " :" (numpy style) or the end of the
#: segment (a list of names with units, as Gains has). Segments: a line, or its parts
#: between "; ".
_ENTRY = re.compile(rf"^{_NAME}(?:\s*,\s*{_NAME})*\s*(?::|$)")


def entries(doc: str) -> set[str]:
    """The names that head an entry of a docstring (not the names it merely mentions)."""
    names = set()
    for line in doc.splitlines():
        for segment in line.strip().split("; "):
            m = _ENTRY.match(segment)
            if m:
                names |= {n for n in re.findall(_NAME, segment[: m.end()]) if n}
    return names


def documented(obj, name: str) -> bool:
    return name in entries(inspect.getdoc(obj) or "")


def test_a_parameter_named_only_in_prose_is_not_documented():
    def f(alpha, beta, gamma_s):
        """Uses alpha and beta in prose only.

        gamma_s [s] : a real entry
        """
    assert not documented(f, "alpha") and not documented(f, "beta")
    assert documented(f, "gamma_s")


@pytest.mark.parametrize("obj", PUBLIC, ids=[o.__name__ for o in PUBLIC])
def test_every_parameter_is_documented(obj):
    target = obj.__init__ if inspect.isclass(obj) and "__init__" in vars(obj) else obj
    if inspect.isclass(obj) and "__init__" not in vars(obj):
        target = obj  # dataclasses: their fields are the parameters
    sig = inspect.signature(target)
    params = [p for p in sig.parameters.values()
              if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL,
                                                                  p.VAR_KEYWORD)
              and not p.name.startswith("_")]
    missing = [p.name for p in params if not documented(obj, p.name)]
    assert not missing, f"{obj.__name__} does not document {missing}"


def test_simulate_documents_its_return_and_default_step():
    doc = inspect.getdoc(sp.simulate)
    assert "Returns" in doc and "SimulationResult" in doc
    assert "0.5/1999 s" in doc  # a quarter of the sample spacing, the actual default


def test_the_api_page_lists_every_module():
    """docs/api.rst names each module of the package (one map with the folders)."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    text = (root / "docs" / "api.rst").read_text()
    missing = []
    for path in sorted((root / "scara_pin").rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts[-1] in ("cli", "commands", "parser") or "sections" in parts:
            continue
        if f"automodule:: {'.'.join(parts)}\n" not in text + "\n":
            missing.append(".".join(parts))
    assert not missing, missing
