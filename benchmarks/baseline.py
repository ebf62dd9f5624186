"""The benchmarks' yardstick: raw ``pin.aba`` calls on the variant, timed in the same run
as the figure they are compared with (this machine's speed varies by up to 2x)."""

from __future__ import annotations

import statistics
import time

import numpy as np
import pinocchio as pin

import scara_pin as sp

#: The calls of the baseline (a study run's 4000 steps make 4000 ABA-derivative and
#: 4000 ABA calls; 16,000 raw calls is the yardstick the issues fix).
CALLS = 16_000


def raw_aba(calls: int = CALLS) -> float:
    """Time [s] of ``calls`` raw ``pin.aba`` calls on rprr."""
    robot = sp.load_robot("rprr")
    m, d = robot.model, robot.model.createData()
    q, v, tau = np.array([0.1, 0.05, 0.7, 0.2]), np.ones(4), np.ones(4)
    t0 = time.perf_counter()
    for _ in range(calls):
        pin.aba(m, d, q, v, tau)
    return time.perf_counter() - t0


def median_time(fn, repeats: int) -> float:
    """The median wall time [s] of ``repeats`` calls of ``fn()``."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)
