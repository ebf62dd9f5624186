"""tools/mutate.py as its user meets it: one-line argument errors, and a signal while a
fault's tests run leaves no process and no copy of the repository behind."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
MUTATE = [sys.executable, str(ROOT / "tools" / "mutate.py")]


@pytest.mark.parametrize("args, needle", [
    (["--only", "ct-kd-zta"], "unknown fault id 'ct-kd-zta' (did you mean 'ct-kd-zeta'?)"),
    (["--only", "NOPE"], "unknown fault id 'NOPE'"),
    (["--timeout", "-1"], "must be a finite number of seconds > 0, got -1"),
    (["--timeout", "nan"], "must be a finite number of seconds > 0, got nan"),
    (["--timeout", "soon"], "not a number: 'soon'"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_bad_arguments_are_one_line_and_run_nothing(args, needle):
    done = subprocess.run([*MUTATE, *args], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done
    assert done.stdout == ""
    assert done.stderr.count("\n") == 1 and needle in done.stderr, done.stderr


def _processes_in(folder: Path) -> list[int]:
    """PIDs of the processes whose working directory lies inside ``folder``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cwd = os.readlink(entry / "cwd")
        except OSError:
            continue
        if cwd.startswith(str(folder)):
            found.append(int(entry.name))
    return found


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_sigterm_while_a_faults_tests_run_leaves_nothing_behind(tmp_path):
    proc = subprocess.Popen([*MUTATE, "--only", "ct-kd-zeta"], env={**os.environ,
                            "TMPDIR": str(tmp_path)}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not _processes_in(tmp_path) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert _processes_in(tmp_path), "the fault's pytest never started"
        time.sleep(1.0)  # inside the tests, with their own children
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 143, (out, err)
    assert err.strip().startswith("mutate: terminated after 0 of 1 faults"), err
    assert "Traceback" not in err
    deadline = time.monotonic() + 10
    while _processes_in(tmp_path) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _processes_in(tmp_path) == []
    assert list(tmp_path.iterdir()) == []


def test_every_fault_has_its_own_id():
    sys.path.insert(0, str(ROOT / "tools"))
    from mutants import MUTANTS

    ids = [m[0] for m in MUTANTS]
    assert len(ids) == len(set(ids)), sorted({i for i in ids if ids.count(i) > 1})
