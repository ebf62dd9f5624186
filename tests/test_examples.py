"""The scripts in examples/ run as a user runs them."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    args = [str(tmp_path / "out.png")] if "plot" in script.name else \
        [str(tmp_path / "sweep")] if "sweep" in script.name else []
    proc = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip()


def test_there_are_examples():
    assert len(EXAMPLES) >= 4
