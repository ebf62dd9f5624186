"""The sixth controller, PD + gravity + friction feedforward: its law by hand, the
recorded torque at the stored states, and what the feedforward buys."""

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import scara_pin as sp
from scara_pin import control
from scara_pin.control.controller import THESIS_GAINS
from scara_pin.dynamics.friction import Friction

EPS = 0.01  # the feedforward's tanh smoothing [rad/s]


def friction_by_hand(v):
    """Eq. 4.11 with the dissipative sign, the study's constants (b 1.5, fc 3, fs 5, ft 100,
    k 2) and tanh(v / EPS)."""
    g = 3.0 + (5.0 - 3.0) * np.exp(-(v / 100.0) ** 2)
    return 2.0 * (g * np.tanh(v / EPS) + 1.5 * v)


def test_the_law_is_pd_plus_the_nominal_friction_at_the_reference_velocity():
    e, de = np.array([0.01, -0.02, 0.003, 0.1]), np.array([0.1, 0.0, -0.2, 1.0])
    vd = np.array([0.5, -0.004, 0.0, 3.0])
    out = control.evaluate("pd-gravity-ff", THESIS_GAINS, e, de, vd=vd)
    g = THESIS_GAINS
    np.testing.assert_allclose(out["u"], g.kp * e + g.kd * de + friction_by_hand(vd),
                               rtol=1e-13)
    np.testing.assert_array_equal(out["du_de"], g.kp)
    np.testing.assert_array_equal(out["du_dde"], g.kd)


@pytest.fixture(scope="module")
def runs(rprr):
    gains = sp.design_gains(rprr, friction=Friction("none"))  # blind to the friction
    return {c: sp.simulate(rprr, "linear-1", c, gains=gains, warn=False)
            for c in ("pd-gravity", "pd-gravity-ff")}


def test_the_recorded_torque_is_the_closed_form_at_the_stored_states(rprr, runs):
    r = runs["pd-gravity-ff"]
    g = r.info.gains
    data = rprr.model.createData()
    gravity = np.array([pin.computeGeneralizedGravity(rprr.model, data, q) for q in r.q])
    u = (np.array(g["kp"]) * (r.q_ref - r.q) + np.array(g["kd"]) * (r.dq_ref - r.dq)
         + gravity + friction_by_hand(r.dq_ref))
    np.testing.assert_allclose(r.u, u, rtol=1e-9, atol=1e-9 * np.abs(u).max())


def test_the_feedforward_holds_the_axes_that_friction_stalls(runs):
    """Same gains, placed without friction (Kp4 = I4 w^2 against 6-10 N m of it), dissipative
    plant friction equal to the nominal: PD + G leaves the tool axis radians behind; the
    feedforward cuts the task error by more than 10x and the tool's to under 0.1 rad."""
    rms = {c: float(np.sqrt(np.mean(np.sum((r.p - r.p_ref) ** 2, axis=1))))
           for c, r in runs.items()}
    tool = {c: float(np.abs(r.q_ref[:, 3] - r.q[:, 3]).max()) for c, r in runs.items()}
    assert rms["pd-gravity-ff"] < rms["pd-gravity"] / 10
    assert tool["pd-gravity"] > 1.0 and tool["pd-gravity-ff"] < 0.1


def test_the_cli_runs_it_and_names_it():
    out = subprocess.run([sys.executable, "-m", "scara_pin.cli", "simulate", "--robot", "rrpr",
                          "--trajectory", "circle-1", "--controller", "pd-gravity-ff",
                          "--t-end", "0.2", "--json"], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["controller"] == "pd-gravity-ff"


@pytest.mark.parametrize("plant_friction, feeds", [("none", False), ("dissipative", True)])
def test_the_feedforward_follows_the_plants_kind_of_friction(plant_friction, feeds):
    """On a plant without friction the law feeds none forward: it is PD + G(q) to the last
    digit (the model stays the plant's); on a plant with friction it feeds the nominal."""
    gains = sp.default_gains(sp.load_robot("rprr"), "pd-gravity", control_rate=1000.0,
                             friction=Friction(plant_friction))
    kw = dict(t_end=0.2, friction=plant_friction, control_rate=1000.0, gains=gains)
    ff = sp.simulate("rprr", "linear-1", "pd-gravity-ff", **kw)
    plain = sp.simulate("rprr", "linear-1", "pd-gravity", **kw)
    if feeds:
        assert np.abs(ff.u - plain.u).max() > 1.0  # N m: the fed-forward friction
    else:
        np.testing.assert_array_equal(ff.u, plain.u)
        np.testing.assert_array_equal(ff.q, plain.q)


def test_the_feedforward_takes_the_plants_share_of_friction_per_joint():
    """With per-joint factors the fed-forward friction of joint j is k_j times the
    nominal (by hand), and a run on such a plant feeds that, not the study's friction on
    every joint."""
    e, de = np.zeros(4), np.zeros(4)
    vd = np.array([0.5, -0.3, 1.0, 3.0])
    k = (1.0, 0.5, 0.25, 0.05)
    plain = control.evaluate("pd-gravity-ff", THESIS_GAINS, e, de, vd=vd)["u"]
    shared = control.evaluate("pd-gravity-ff", THESIS_GAINS, e, de, vd=vd,
                              friction=Friction("dissipative", joint_scale=k))["u"]
    np.testing.assert_allclose(shared, plain * np.array(k), rtol=1e-13)
    np.testing.assert_allclose(plain, friction_by_hand(vd), rtol=1e-13)
    from scara_pin.sim.simulate import plan_run
    plan = plan_run(sp.RunSpec("rprr", "linear-1", "pd-gravity-ff",
                               friction=Friction("dissipative", joint_scale=k)))
    assert plan.controller.friction.joint_scale == k
