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


def test_the_tour_notebook_is_stored_without_outputs_and_runs_without_error():
    """examples/tour.ipynb through nbclient (a real kernel); any error in a cell fails."""
    import nbformat
    from nbclient import NotebookClient
    path = Path(__file__).resolve().parent.parent / "examples" / "tour.ipynb"
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    html = [o["data"]["text/html"] for c in code for o in c.outputs
            if o.get("output_type") in ("execute_result", "display_data")
            and "text/html" in o.get("data", {})]
    assert any("<table>" in h and "[m]" in h for h in html)  # tables with units
    assert any("<iframe" in h and "srcdoc" in h for h in html)  # the animation, no server
