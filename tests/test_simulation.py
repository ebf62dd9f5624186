"""The closed loop: energy, a linear closed form, scheme agreement, the study matrix."""

import json
import warnings

import numpy as np
import pinocchio as pin
import pytest

import scara_pin as sp
from scara_pin.closed_loop import ClosedLoop
from scara_pin.controllers import THESIS_GAINS, Controller
from scara_pin.friction import Friction
from scara_pin.integrators import DivergenceError, integrate_fixed, ros2_step
from scara_pin.metrics import contour_error, joint_error, summary, task_error, torque
from scara_pin.params import ScaraPinError
from scara_pin.plant import PinocchioPlant
from scara_pin.result import SimulationResult
from scara_pin.simulate import simulate
from scara_pin.trajectory import STUDY_TRAJECTORIES, SingularPathWarning

ZERO = THESIS_GAINS.replace(kp=np.zeros(4), kd=np.zeros(4), ks=np.zeros(4), lam=np.zeros(4))


def constant_reference(q0):
    return lambda t, side=1: (q0, np.zeros(4), np.zeros(4), np.zeros(4))


def energy(robot, Y):
    m, d = robot.model, robot.data
    return np.array([pin.computeKineticEnergy(m, d, y[:4], y[4:8])
                     + pin.computePotentialEnergy(m, d, y[:4]) for y in Y])


@pytest.mark.parametrize("scheme, order", [("rk4", 4), ("ros2", 2)])
def test_free_motion_conserves_energy_to_the_schemes_order(robot, scheme, order):
    loop = ClosedLoop(PinocchioPlant(robot), Controller("pd", ZERO), Friction("none"),
                      constant_reference(np.zeros(4)))
    y0 = np.array([0.1, 0.3, -0.2, 0.0, 2.0, -1.0, 3.0, 5.0])
    drifts = []
    for h in (4e-3, 2e-3):
        step = loop.rk4_step if scheme == "rk4" else loop.ros2_step
        _, Y = integrate_fixed(step, 0.0, y0, h, int(round(0.4 / h)))
        E = energy(robot, Y)
        drifts.append(abs(E[-1] - E[0]))
    assert drifts[1] < drifts[0]
    assert np.log2(drifts[0] / drifts[1]) == pytest.approx(order, abs=0.6)
    assert drifts[1] < (1e-6 if scheme == "rk4" else 1e-2)


def test_pd_on_the_prismatic_joint_matches_its_closed_form(rprr):
    """m e'' + Kd e' + Kp e = m g for the slider (M22 = 8 kg, no coupling, no friction)."""
    m, g = 8.0, 9.81
    kp, kd = THESIS_GAINS.kp[1], THESIS_GAINS.kd[1]
    q_ref = np.array([0.2, 0.05, 0.9, 0.0])
    loop = ClosedLoop(PinocchioPlant(rprr), Controller("pd"), Friction("none"),
                      constant_reference(q_ref))
    y0 = np.zeros(8)
    y0[:4] = q_ref
    y0[1] = q_ref[1] - 0.01  # e(0) = 0.01 m, e'(0) = 0
    h = 2e-4
    t, Y = integrate_fixed(loop.ros2_step, 0.0, y0, h, 5000)
    e = q_ref[1] - Y[:, 1]
    s1, s2 = np.roots([m, kd, kp])
    e_ss = m * g / kp
    # e = e_ss + A exp(s1 t) + B exp(s2 t), A + B = e0 - e_ss, s1 A + s2 B = 0
    A = (0.01 - e_ss) * s2 / (s2 - s1)
    B = (0.01 - e_ss) - A
    exact = e_ss + A * np.exp(s1 * t) + B * np.exp(s2 * t)
    np.testing.assert_allclose(e, exact, atol=2e-7)
    np.testing.assert_allclose(Y[:, [0, 2, 3]], np.tile(q_ref[[0, 2, 3]], (len(t), 1)), atol=1e-12)


def test_fused_ros2_step_equals_the_dense_one(rprr):
    for kind in ("pd-smc", "apd-smc"):
        ref = sp.load_robot("rprr")
        loop = ClosedLoop(PinocchioPlant(ref), Controller(kind), Friction("published"),
                          constant_reference(np.array([0.3, 0.1, 1.2, 0.5])))
        rng = np.random.default_rng(0)
        y = rng.normal(0, 0.3, loop.ny)
        for h in (1e-5, 5e-4):
            fused = loop.ros2_step(0.0, y, h)
            dense = ros2_step(loop.rhs, 0.0, y, h, loop.jacobian, loop.dfdt)
            np.testing.assert_allclose(fused, dense, rtol=1e-10, atol=1e-12)


def test_closed_loop_jacobian_against_finite_differences(rprr):
    fric = Friction("dissipative", smooth_eps=0.5)
    loop = ClosedLoop(PinocchioPlant(rprr), Controller("apd-smc"), fric,
                      constant_reference(np.array([0.3, 0.1, 1.2, 0.5])))
    y = np.array([0.3, 0.1, 1.2, 0.5, 0.2, -0.1, 0.4, 0.3, 1.0, -2.0, 0.5, 0.1])
    y[:4] += 1e-3  # |s| < phi: inside the boundary layer, where the Jacobian is smooth
    J = loop.jacobian(0.0, y)
    h = 1e-7
    fd = np.column_stack([(loop.rhs(0.0, y + h * e) - loop.rhs(0.0, y - h * e)) / (2 * h)
                          for e in np.eye(12)])
    np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-3 * np.abs(J).max() * 1e-3)


def test_ros2_and_rk4_agree_on_the_stiff_study_case():
    """5 ms of linear-1, variant, APD-SMC with the study's gains (closed-loop
    eigenvalues near -7e6 1/s): RK4 substepped inside its stability limit (h = 2e-7 s)
    against ROS2 at 20 and 10 us, which converges to it at second order.
    Friction with a smooth sign (tanh, eps 0.01 rad/s): with sign(dq) the ODE is
    discontinuous and neither scheme converges at its order."""
    kw = dict(t_end=0.005, warn=False, friction=Friction("dissipative", smooth_eps=0.01))
    rk4 = simulate("rprr", "linear-1", "apd-smc", integrator="rk4", dt=2e-5,
                   rk4_max_substeps=400, **kw)
    assert rk4.settings["substeps"] >= 50
    diffs = []
    for dt, every in ((2e-5, 1), (1e-5, 2)):
        ros2 = simulate("rprr", "linear-1", "apd-smc", integrator="ros2", dt=dt, **kw)
        diffs.append(np.abs(ros2.q[::every] - rk4.q).max())
        assert np.abs(ros2.u[::every] - rk4.u).max() < 1e-4 * np.abs(rk4.u).max()
    assert diffs[0] < 1e-3 * np.abs(rk4.e).max()
    assert np.log2(diffs[0] / diffs[1]) == pytest.approx(2.0, abs=0.3)


def test_rk4_refuses_an_unstable_step_and_names_the_step_needed():
    with pytest.raises(ScaraPinError, match=r"RK4 needs dt <= [0-9.e-]+ s .*ros2"):
        simulate("rprr", "linear-1", "apd-smc", integrator="rk4", dt=5e-4, warn=False)


STUDY = [(r, tr, c) for r in ("rprr", "rrpr") for tr in STUDY_TRAJECTORIES
         for c in ("pd", "pd-smc", "apd-smc")]


@pytest.fixture(scope="module")
def study_runs():
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularPathWarning)
        for key in STUDY:
            out[key] = simulate(*key, conventions="published")
    return out


@pytest.mark.parametrize("key", STUDY, ids=["-".join(k) for k in STUDY])
def test_every_controller_tracks_every_study_trajectory(study_runs, key):
    r = study_runs[key]
    assert np.all(np.isfinite(r.q)) and len(r.t) == 2000
    je = joint_error(r)
    assert np.all(np.abs(je["mean"]) < 0.05)
    assert np.all(je["sd"] < 0.05)
    assert np.abs(task_error(r)["mean"]).max() < 0.05


@pytest.mark.parametrize("robot_name", ["rprr", "rrpr"])
@pytest.mark.parametrize("traj", list(STUDY_TRAJECTORIES))
def test_smc_controllers_beat_pd_on_joint_2(study_runs, robot_name, traj):
    pd = abs(joint_error(study_runs[(robot_name, traj, "pd")])["mean"][1])
    for c in ("pd-smc", "apd-smc"):
        assert abs(joint_error(study_runs[(robot_name, traj, c)])["mean"][1]) < 0.5 * pd


def test_published_pd_joint1_signed_max_is_zero(study_runs):
    r = study_runs[("rprr", "linear-1", "pd")]
    assert torque(r)["max"][0] == 0.0  # u(0) = 0 and u < 0 afterwards, as published
    assert torque(r)["peak_abs"][0] > 1.0


def test_result_records_settings_and_round_trips(tmp_path, study_runs):
    r = study_runs[("rprr", "circle-2", "apd-smc")]
    s = r.settings
    assert (s["friction"], s["reference"], s["gravity"], s["task_frame"]) == \
        ("published", "published", 9.8, "published")
    assert s["integrator"] == "ros2" and s["dt"] == pytest.approx(1 / 1999)
    path = r.save(tmp_path / "run.npz")
    back = SimulationResult.load(path)
    for k in SimulationResult.ARRAYS:
        np.testing.assert_array_equal(getattr(back, k), getattr(r, k))
    assert back.settings == s
    csv = r.to_csv(tmp_path / "run.csv")
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (2000, 1 + 7 * 4 + 6)
    np.testing.assert_allclose(data[:, 1:5], r.q)
    json.dumps(summary(r))  # JSON-ready


def test_fk_of_the_result_and_contour_error(study_runs):
    r = study_runs[("rrpr", "circle-2", "pd")]
    robot = sp.load_robot("rrpr")
    np.testing.assert_allclose(r.p, sp.fk(robot, r.q)[:, :3], atol=1e-12)
    c = contour_error(r)
    err = np.linalg.norm(r.p - r.p_ref, axis=1)
    assert 0 < c["max"] <= err.max() + 1e-12  # the path is never farther than the target


def test_physical_conventions_differ_only_where_they_should():
    r = simulate("rprr", "linear-2", "pd-smc", t_end=0.2)
    assert (r.settings["friction"], r.settings["reference"], r.settings["gravity"]) == \
        ("dissipative", "analytic", 9.81)
    assert r.settings["dt"] == 5e-4


class NaNPlant:
    name = "nan"

    def __init__(self, robot):
        self.inner = PinocchioPlant(robot)

    def aba(self, q, dq, tau):
        return np.full(4, np.nan)

    def aba_derivatives(self, q, dq, tau):
        ddq, A, B, minv = self.inner.aba_derivatives(q, dq, tau)
        return np.full(4, np.nan), A, B, minv


def test_diverging_run_stops_with_time_and_joint(rprr):
    message = r"diverged at t = 0.0005 s: q\[1\] = nan \(ros2.*check the plant"
    with pytest.raises(DivergenceError, match=message):
        simulate(rprr, "linear-1", "pd", plant=NaNPlant(rprr), warn=False)


@pytest.mark.parametrize("kwargs, message", [
    (dict(robot="scara"), "unknown robot"),
    (dict(trajectory="spiral"), "unknown trajectory"),
    (dict(controller="pid"), "unknown controller"),
    (dict(dt=-1e-3), "dt must be"),
    (dict(dt=float("nan")), "dt must be"),
    (dict(integrator="euler"), "unknown integrator"),
    (dict(conventions="matlab"), "unknown conventions"),
    (dict(gains=None), "gains"),
])
def test_bad_simulation_input(kwargs, message):
    args = dict(robot="rprr", trajectory="linear-1", controller="pd")
    args.update(kwargs)
    if kwargs.get("gains", 1) is None:
        with pytest.raises(ScaraPinError, match="NaN"):
            THESIS_GAINS.replace(kp=np.array([np.nan, 1, 1, 1]))
        return
    with pytest.raises(ScaraPinError, match=message):
        simulate(args.pop("robot"), args.pop("trajectory"), args.pop("controller"), **args)
