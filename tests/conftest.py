import numpy as np
import pytest

import scara_pin as sp


@pytest.fixture(scope="session", params=["rprr", "rrpr"])
def robot(request):
    return sp.load_robot(request.param)


@pytest.fixture(scope="session")
def rprr():
    return sp.load_robot("rprr")


@pytest.fixture(scope="session")
def rrpr():
    return sp.load_robot("rrpr")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_states(robot, rng, n):
    """Random states inside the joint limits (|theta| <= pi)."""
    lo = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(robot.model.upperPositionLimit, np.pi)
    q = rng.uniform(lo, hi, size=(n, robot.nq))
    dq = rng.uniform(-2, 2, size=(n, robot.nv))
    return q, dq


def _kernels_cached() -> bool:
    """numba's on-disk cache holds the engine's main loop for the source as it is (its
    index exists and its stamp matches); False when it cannot tell."""
    try:
        from scara_pin.engine import kernels

        return bool(kernels.ros2_run_packed._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - a probe: compile when unsure
        return False


def pytest_configure(config):
    """On a cold cache with several xdist workers, compile the kernels and what the tests
    compile beside them once, in two processes at once (each half of them,
    ``tests/precompile.py``), before the workers start: each worker then loads them
    instead of compiling its own."""
    import subprocess
    import sys
    from pathlib import Path

    workers = getattr(config.option, "numprocesses", None)
    if hasattr(config, "workerinput") or not isinstance(workers, int) or workers < 2:
        return
    if _kernels_cached():
        return
    script = Path(__file__).resolve().parent / "precompile.py"
    parts = [subprocess.Popen([sys.executable, str(script), str(k)]) for k in (0, 1)]
    for p in parts:
        p.wait()


#: The longest test files, longest first: with ``--dist loadfile`` a worker takes files
#: in the order collected, so these start first and the many short files fill the other
#: worker around them (longest-first scheduling), instead of one long file ending the
#: run alone.
LONGEST_FIRST = ("test_report.py", "test_design_studies.py", "test_processes.py",
                 "test_hostile.py", "test_examples.py", "test_sweep.py", "test_actuators.py",
                 "test_delay_and_curve.py", "test_viz.py", "test_timing.py")


def pytest_collection_modifyitems(config, items):
    """Collect the files of :data:`LONGEST_FIRST` first, in that order; the rest and each
    file's own tests keep their order."""
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
