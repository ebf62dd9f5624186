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
