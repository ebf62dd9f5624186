"""Lockstep batches equal the runs done one by one."""

import numpy as np
import pytest

from scara_pin.batch import run_batched, simulate_batch
from scara_pin.experiments import RunSpec, run_spec


@pytest.mark.parametrize("controller", ["pd", "pd-smc", "apd-smc"])
def test_lockstep_batch_equals_single_runs(controller):
    specs = [RunSpec("rprr", "linear-1", controller, payload=0.0, t_end=0.4),
             RunSpec("rprr", "circle-2", controller, payload=1.5, friction_scale=2.0,
                     t_end=0.4),
             RunSpec("rrpr", "linear-2", controller, mass_scale=(("tool", 1.3),),
                     gain_scale=(("kd", 0.5), ("kp", 2.0)), t_end=0.4)]
    batch = simulate_batch(specs)
    for spec, b in zip(specs, batch, strict=True):
        a = run_spec(spec)
        np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.u, a.u, rtol=1e-9, atol=1e-8)
        np.testing.assert_allclose(b.tau_hat, a.tau_hat, rtol=1e-9, atol=1e-8)
        assert b.settings["lockstep_batch"] == 3
        assert b.settings["gains"] == a.settings["gains"]


def test_run_batched_keeps_the_order_and_runs_the_rest_alone():
    specs = [RunSpec("rprr", "linear-1", "pd", t_end=0.2),
             RunSpec("rprr", "linear-1", "pd", t_end=0.2, control_rate=2e4,
                     gain_scale=(("kp", 0.001), ("kd", 0.001))),  # sampled data: alone
             RunSpec("rrpr", "linear-1", "apd-smc", t_end=0.2),
             RunSpec("rprr", "linear-2", "pd", t_end=0.2)]
    out = run_batched(specs)
    for spec, r in zip(specs, out, strict=True):
        assert r.settings["trajectory"] == spec.trajectory
        assert r.settings["controller"] == spec.controller
    assert "lockstep_batch" not in out[1].settings
    assert out[0].settings["lockstep_batch"] == 2
