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


def documented(obj, name: str) -> bool:
    doc = inspect.getdoc(obj) or ""
    return re.search(rf"(^|[\s,(`]){re.escape(name)}([\s,:)`]|$)", doc) is not None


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
