"""Gain tuning over a scenario."""

import math

import numpy as np
import pytest

from scara_pin.core.errors import ScaraPinError
from scara_pin.sim.simulate import simulate
from scara_pin.sim.spec import RunSpec
from scara_pin.sweeps.tuning import tune

BASE = [RunSpec("rprr", "linear-1", "pd", "physical", t_end=0.3)]


def test_grid_tuning_of_pd_prefers_stiffer_proportional_gains():
    res = tune("pd", BASE, parameters=["kp"], bounds=(0.1, 10.0), points=3, workers=1)
    by_kp = {round(c.scales["kp"], 6): c.objective for c in res.evaluated}
    # PD's tracking error falls as Kp grows (the gravity offset m g / Kp shrinks)
    assert by_kp[0.1] > by_kp[1.0] > by_kp[10.0]
    assert res.best.scales["kp"] == pytest.approx(10.0)
    assert res.best_gains().kp[1] == pytest.approx(25000.0)
    # the best candidate's objective is the RMS task error of a run with best_gains(),
    # computed here from the tool positions, independent of tuning's own path
    best_run = simulate(spec=BASE[0].replace(gains=res.best_gains()))
    assert res.best.objective == pytest.approx(_pose_objective(best_run), rel=1e-12)
    assert res.thesis.objective == pytest.approx(_pose_objective(simulate(spec=BASE[0])),
                                                 rel=1e-12)
    assert res.best.position_rms == pytest.approx(_task_rms(best_run), rel=1e-12)


def _task_rms(run) -> float:
    """sqrt(mean ||p_ref - p||^2) over the samples [m]."""
    return float(np.sqrt(np.mean(np.sum((run.p_ref - run.p) ** 2, axis=1))))


def _pose_objective(run) -> float:
    """The stated objective: RMS position error + 0.05 m x RMS yaw error, the yaw taken
    here as the sum of the SCARA's vertical revolute joints (rprr: 1, 3, 4)."""
    yaw_error = (run.q_ref - run.q)[:, [0, 2, 3]].sum(axis=1)
    return _task_rms(run) + 0.05 * float(np.sqrt(np.mean(yaw_error**2)))


def test_the_force_limit_binds_the_slider_and_the_torque_limit_the_revolute_joints():
    """The slider alone needs ~80 N against gravity: a 10 N force limit makes every
    candidate infeasible, a 10 N m torque limit does not look at it; each peak is the
    largest binned peak of its own kind of joint (by hand from binned_peak)."""
    from scara_pin.sim.batch import run_many
    from scara_pin.sweeps.tuning import binned_peak

    res = tune("pd", BASE, parameters=["kd"], bounds=(0.5, 2.0), points=2,
               max_peak_force=10.0, workers=1)
    assert all(math.isinf(c.objective) for c in res.evaluated)
    assert "peak force" in res.thesis.note and "N > 10 N" in res.thesis.note
    runs = run_many([s.replace(controller="pd") for s in BASE], workers=1)
    by_hand = [binned_peak(r) for r in runs]
    assert res.thesis.peak_force == pytest.approx(max(p[1] for p in by_hand))  # rprr's slider
    assert res.thesis.peak_torque == pytest.approx(max(p[[0, 2, 3]].max() for p in by_hand))
    loose = tune("pd", BASE, parameters=["kd"], bounds=(0.5, 2.0), points=2,
                 max_peak_torque=1.01 * res.thesis.peak_torque, workers=1)
    assert math.isfinite(loose.thesis.objective)  # its ~80 N force is not held to N m


def test_bad_tuning_input():
    with pytest.raises(ScaraPinError, match="unknown gain"):
        tune("pd", BASE, parameters=["kx"])
    with pytest.raises(ScaraPinError, match="bounds"):
        tune("pd", BASE, bounds=(2.0, 1.0))
