"""The one engine: equal to the numpy steps it replaced, convergence orders against
closed forms, energy, scipy's Radau, divergence errors, any robot."""

import json
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import scara_pin as sp
from scara_pin.control.controller import THESIS_GAINS, Controller
from scara_pin.dynamics.friction import Friction, FrictionParams
from scara_pin.dynamics.plant import PinocchioPlant
from scara_pin.engine.fixed_step import Engine
from scara_pin.engine.integrators import DivergenceError
from scara_pin.motion.trajectory import joint_trajectory, make_reference
from scara_pin.sim.simulate import simulate

DATA = Path(__file__).parent / "data"


class ConstantTable:
    """A reference table holding q_ref constant (zero velocity and rates)."""

    def __init__(self, q_ref, n_t=20_002):
        q = np.tile(np.asarray(q_ref, float), (n_t, 1))
        z = np.zeros_like(q)
        self.h = 1.0
        self.right = self.left = (q, z, z, z)


def slider_gains(kp, kd):
    """PD on joint 2 only; the other joints are free."""
    z = np.zeros(4)
    return THESIS_GAINS.replace(kp=np.array([0, kp, 0, 0.0]), kd=np.array([0, kd, 0, 0.0]),
                                ks=z, lam=z)


# ------------------------------------------------------------------ equality
def _recorded_cases():
    sys.path.insert(0, str(DATA))
    try:
        from record_engine_reference import cases
    finally:
        sys.path.pop(0)
    return list(cases())


@pytest.fixture(scope="module")
def recorded():
    return np.load(DATA / "engine_reference.npz")


@pytest.mark.parametrize("name, kw", _recorded_cases(), ids=[c[0] for c in _recorded_cases()])
def test_engine_equals_the_numpy_steps_it_replaced(recorded, name, kw):
    """The 24 study runs under both conventions, RK4 (with substeps), noise, a torque
    limit, sampled-data control and a payload, recorded from the numpy ROS2/RK4 steps
    before they were removed (tests/data/record_engine_reference.py)."""
    key = name.replace("/", "__")
    if kw.get("conventions") == "published":
        kw = {"dt": 1 / 1999, **kw}  # the step of the recording (then the default)
    r = simulate(**{"warn": False, **kw})
    idx = recorded[f"{key}__idx"]
    assert len(r.t) == int(recorded[f"{key}__n"])
    np.testing.assert_array_equal(r.t[idx], recorded[f"{key}__t"])
    np.testing.assert_allclose(r.q[idx], recorded[f"{key}__q"], rtol=0, atol=1e-13)
    np.testing.assert_allclose(r.dq[idx], recorded[f"{key}__dq"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(r.tau_hat[idx], recorded[f"{key}__tau_hat"], rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(r.u[idx], recorded[f"{key}__u"], rtol=1e-9, atol=1e-8)


# ------------------------------------------------------------------ closed forms
def _slider_run(rprr, integrator, h, T=0.2, rates=False):
    """m e'' + Kd e' + Kp e = m g on the slider of rprr (M22 = 8 kg, uncoupled)."""
    kp, kd = 400.0, 40.0
    q_ref = np.array([0.2, 0.05, 0.9, 0.0])
    engine = Engine(PinocchioPlant(rprr), Controller("pd", slider_gains(kp, kd)),
                    Friction("none"), ConstantTable(q_ref), n=4, rates=rates)
    y0 = np.zeros(12)
    y0[:4] = q_ref
    y0[1] -= 0.01
    out = engine.run(y0, h, int(round(T / h)), integrator=integrator)
    m, g = 8.0, 9.81
    s1, s2 = np.roots([m, kd, kp])
    e_ss = m * g / kp
    A = (0.01 - e_ss) * s2 / (s2 - s1)
    B = (0.01 - e_ss) - A
    exact = (e_ss + A * np.exp(s1 * out.t) + B * np.exp(s2 * out.t)).real
    return out, q_ref[1] - out.Y[:, 1], exact, q_ref


@pytest.mark.parametrize("integrator, order", [("rk4", 4), ("ros2", 2)])
def test_convergence_order_against_the_slider_closed_form(rprr, integrator, order):
    errs = []
    for h in (4e-3, 2e-3, 1e-3):
        _, e, exact, _ = _slider_run(rprr, integrator, h)
        errs.append(np.abs(e - exact).max())
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(rates, order, atol=0.25)


def test_slider_pd_matches_its_closed_form_and_leaves_the_free_joints(rprr):
    out, e, exact, q_ref = _slider_run(rprr, "ros2", 1e-4, T=1.0)
    np.testing.assert_allclose(e, exact, atol=2e-7)
    np.testing.assert_allclose(out.Y[:, [0, 2, 3]], np.tile(q_ref[[0, 2, 3]], (len(out.t), 1)),
                               atol=1e-12)


@pytest.mark.parametrize("integrator, order", [("rk4", 4), ("ros2", 2)])
def test_free_motion_conserves_energy_to_the_schemes_order(robot, integrator, order):
    z = np.zeros(4)
    free = THESIS_GAINS.replace(kp=z, kd=z, ks=z, lam=z)
    engine = Engine(PinocchioPlant(robot), Controller("pd", free), Friction("none"),
                    ConstantTable(z), n=4, rates=False)
    y0 = np.array([0.1, 0.3, -0.2, 0.0, 2.0, -1.0, 3.0, 5.0, 0, 0, 0, 0])
    m, d = robot.model, robot.model.createData()
    drifts = []
    for h in (4e-3, 2e-3):
        Y = engine.run(y0, h, int(round(0.4 / h)), integrator=integrator).Y

        def energy(y):
            return (pin.computeKineticEnergy(m, d, y[:4], y[4:8])
                    + pin.computePotentialEnergy(m, d, y[:4]))
        drifts.append(abs(energy(Y[-1]) - energy(Y[0])))
    assert np.log2(drifts[0] / drifts[1]) == pytest.approx(order, abs=0.6)
    assert drifts[1] < (1e-6 if integrator == "rk4" else 1e-2)


def test_ros2_time_derivative_term_keeps_second_order(rprr):
    """A reference-driven stiff loop (APD-SMC, linear-1, smooth friction): ROS2 with the
    df/dt term converges at second order to a fine RK4 run."""
    kw = dict(t_end=0.004, warn=False, friction=Friction("dissipative", smooth_eps=0.01))
    rk4 = simulate("rprr", "linear-1", "apd-smc", integrator="rk4", dt=2e-5,
                   rk4_max_substeps=400, **kw)
    assert rk4.info.substeps >= 50 and rk4.info.step_check["substeps"] == rk4.info.substeps
    diffs = []
    for dt, every in ((2e-5, 1), (1e-5, 2)):
        ros2 = simulate("rprr", "linear-1", "apd-smc", dt=dt, **kw)
        diffs.append(np.abs(ros2.q[::every] - rk4.q).max())
    assert diffs[0] < 1e-3 * np.abs(rk4.e).max()
    assert np.log2(diffs[0] / diffs[1]) == pytest.approx(2.0, abs=0.3)


def test_engine_agrees_with_scipy_radau_on_a_smooth_case():
    """Physical conventions with a smooth friction sign on the double pendulum: ROS2
    against solve_ivp (Radau, rtol 1e-8, the analytic Jacobian)."""
    traj = joint_trajectory([0.0, 0.0], [0.6, -0.4], 0.5)
    gains = sp.design_gains(sp.load_robot("double_pendulum"), bandwidth_hz=10.0)
    kw = dict(trajectory=traj, controller="apd-smc", t_end=0.5, gains=gains,
              friction=Friction("dissipative", FrictionParams().scaled(0.01), smooth_eps=0.5))
    radau = simulate("double_pendulum", integrator="scipy", dt=1e-3,
                     scipy_options=dict(rtol=1e-8, atol=1e-10), **kw)
    ros2 = simulate("double_pendulum", dt=1e-4, **kw)
    np.testing.assert_allclose(ros2.q[::10], radau.q, rtol=0, atol=2e-6)
    assert np.abs(radau.q[-1] - radau.q[0]).max() > 0.3  # it moved


def test_a_diverging_step_names_the_time_and_the_component(rprr):
    engine = Engine(PinocchioPlant(rprr), Controller("pd"), Friction("none"),
                    ConstantTable([0.2, 0.05, 0.9, 0.0]), n=4, rates=False)
    y0 = np.zeros(12)
    with pytest.raises(DivergenceError, match=r"diverged at t = [0-9.e-]+ s: (q|dq) of joint \d = "
                                              r".*\(rk4, step 0\.001 s\); use a smaller step"):
        engine.run(y0, 1e-3, 100, integrator="rk4")


class NaNPlant:
    name = "nan"

    def __init__(self, robot):
        self.inner = PinocchioPlant(robot)

    def aba(self, q, dq, tau):
        return np.full(4, np.nan)

    def aba_derivatives(self, q, dq, tau):
        ddq, A, B, minv = self.inner.aba_derivatives(q, dq, tau)
        return np.full(4, np.nan), A, B, minv


def test_a_plant_that_returns_nan_stops_the_run_with_time_and_joint(rprr):
    message = r"diverged at t = 0.0005 s: q of joint 1 = nan \(ros2.*check the plant"
    with pytest.raises(DivergenceError, match=message):
        simulate(rprr, "linear-1", "pd", plant=NaNPlant(rprr), warn=False)


# ------------------------------------------------------------------ any robot
@pytest.mark.parametrize("name, q_end", [("double_pendulum", [0.8, -0.5]),
                                         ("ur5", [0.5, -0.6, 0.9, -0.4, 0.3, 0.7])])
@pytest.mark.parametrize("controller", ["pd", "pd-smc", "apd-smc"])
def test_any_robot_tracks_a_joint_quintic(name, q_end, controller):
    robot = sp.load_robot(name)
    gains = sp.design_gains(robot, bandwidth_hz=8.0, damping=1.0)
    traj = sp.joint_trajectory(np.zeros(robot.nq), q_end, 1.0)
    r = simulate(robot, traj, controller, gains=gains, t_end=1.5)
    assert r.n_joints == robot.nv and r.q.shape == (len(r.t), robot.nv)
    assert np.all(np.isfinite(r.q))
    span = np.abs(np.asarray(q_end)).max()
    # PD without gravity compensation sags; the sliding-mode and adaptive terms help
    limit = {"pd": 0.5, "pd-smc": 0.3, "apd-smc": 0.1}[controller]
    assert np.abs(r.e[-1]).max() < limit * span
    np.testing.assert_allclose(r.q_ref[-1], q_end, atol=1e-12)


def test_the_gain_rule_without_friction_places_each_joint_by_its_largest_inertia():
    robot = sp.load_robot("double_pendulum")
    g = sp.design_gains(robot, bandwidth_hz=4.0, damping=0.7, friction=Friction("none"))
    w = 2 * np.pi * 4.0
    # the largest M_jj over q: M11 is largest with the pendulum stretched (q2 = 0)
    M = sp.mass_matrix(robot, np.zeros(2))
    q2 = np.linspace(-np.pi, np.pi, 721)
    M22 = [sp.mass_matrix(robot, np.array([0.0, a]))[1, 1] for a in q2]
    np.testing.assert_allclose(g.kp / w**2, [M[0, 0], max(M22)], rtol=0.02)
    np.testing.assert_allclose(g.kd, 2 * 0.7 * g.kp / w, rtol=1e-12)
    np.testing.assert_allclose(g.lam, w)
    np.testing.assert_allclose(g.ks, g.phi * g.kd / 2)
    np.testing.assert_allclose(g.phi, w * 0.02)  # lambda times the static error bound
    np.testing.assert_allclose(g.sigma, g.kp / 10)


def test_the_study_gains_stay_the_default_for_the_scaras():
    r = simulate("rrpr", "linear-1", "pd", t_end=0.01)
    assert r.info.gains == THESIS_GAINS.as_dict()


def test_joint_trajectory_refuses_points_outside_the_limits():
    with pytest.raises(sp.ScaraPinError,
                       match=r"q_end of joint 2 \(\w+\) = 10 is outside its limits"):
        simulate("rprr", sp.joint_trajectory([0, 0, 0, 0], [0, 10, 0, 0]), "pd")


def test_gains_of_the_wrong_length_are_refused():
    with pytest.raises(sp.ScaraPinError, match="gains are for 4 joints, ur5_robot has 6"):
        simulate("ur5", sp.joint_trajectory(np.zeros(6), np.ones(6) * 0.1), "pd",
                 gains=THESIS_GAINS)


def test_result_round_trips_with_its_spec_and_info(tmp_path):
    r = simulate("rprr", "circle-2", "apd-smc", conventions="published", t_end=0.2)
    path = r.save(tmp_path / "run.npz")
    back = sp.SimulationResult.load(path)
    for k in sp.SimulationResult.ARRAYS:
        np.testing.assert_array_equal(getattr(back, k), getattr(r, k))
    assert back.info == r.info and back.spec == r.spec
    assert "apd-smc" in repr(r) and "samples" in repr(r)
    json.dumps(r.info.as_dict(), allow_nan=False)


# ------------------------------------------------------------------ the two baselines
def test_pd_gravity_holds_a_static_pose_with_zero_steady_error():
    """Without friction, PD + G(q) at a static pose is exact: e = 0 for all time; the
    study's PD sags by G/Kp (the slider's weight over its Kp, toward that value)."""
    pose = [0.1, 0.05, 0.3, 0.0]
    hold = sp.joint_trajectory(pose, pose, 0.5)
    r = simulate("rprr", hold, "pd-gravity", friction="none", t_end=1.0)
    assert np.abs(r.e).max() < 1e-12
    pd = simulate("rprr", hold, "pd", friction="none", t_end=6.0)
    G = sp.gravity(sp.load_robot("rprr"), np.array(pose))
    np.testing.assert_allclose(pd.e[-1, 1], G[1] / THESIS_GAINS.kp[1], rtol=2e-3)


def test_computed_torque_with_the_exact_model_tracks_to_round_off():
    """RK4 on the exact-model loop: M^-1 (u - C dq - G) is the commanded acceleration,
    and the error stays at round-off while the robot moves."""
    r = simulate("rprr", "circle-2", "computed-torque", friction="none", integrator="rk4",
                 dt=1e-4, t_end=0.2)
    assert np.abs(r.q[-1] - r.q[0]).max() > 0.01
    assert np.abs(r.e).max() < 1e-11
    robot = sp.load_robot("rprr")
    g = r.info.gains
    for i in (50, 1000, 1999):
        ddq = sp.forward_dynamics(robot, r.q[i], r.dq[i], r.u[i])
        ddq_ref = make_reference(robot, "circle-2", warn=False).evaluate([r.t[i]])[2][0]
        cmd = ddq_ref + np.array(g["kp"]) * r.e[i] + np.array(g["kd"]) * (r.dq_ref[i] - r.dq[i])
        np.testing.assert_allclose(ddq, cmd, atol=1e-8)


@pytest.mark.parametrize("controller", ["pd-gravity", "computed-torque"])
def test_model_based_controllers_agree_with_radau(controller):
    fric = Friction("dissipative", smooth_eps=0.5)
    kw = dict(friction=fric, t_end=0.3)
    radau = simulate("rrpr", "circle-2", controller, integrator="scipy", dt=1e-3,
                     scipy_options=dict(rtol=1e-9, atol=1e-11), **kw)
    ros2 = simulate("rrpr", "circle-2", controller, dt=1e-4, **kw)
    np.testing.assert_allclose(ros2.q[::10], radau.q, rtol=0, atol=1e-7)


@pytest.mark.parametrize("integrator", ["ros2", "rk4"])
def test_progress_rises_to_one_without_skipping_the_run(integrator):
    """The engine reports progress in chunks; the fractions rise and the last is 1."""
    kw = {}
    if integrator == "rk4":  # RK4 needs soft gains (and substeps) to be stable at 0.5 ms
        kw = dict(controller="pd", dt=5e-4, rk4_max_substeps=8,
                  gains=sp.design_gains(sp.load_robot("rprr"), bandwidth_hz=2.0,
                                        friction=Friction("none")))
    seen = []
    r = simulate(robot="rprr", trajectory="linear-1", t_end=0.2, integrator=integrator,
                 progress=seen.append, **kw)
    assert len(seen) >= 10 and seen == sorted(seen) and seen[-1] == pytest.approx(1.0)
    assert r.t[-1] == pytest.approx(0.2)


def _digital_gains():
    return sp.default_gains(sp.load_robot("rprr"), "apd-smc", control_rate=1000.0)


def test_sampled_data_adaptation_steps_by_tc_sigma_s_at_each_instant():
    """Under sampled-data control tau_hat[k+1] = tau_hat[k] + Tc sigma s[k], with
    s = de + lam e at the instant (the digital form of Eq. 4.10)."""
    g = _digital_gains()
    r = simulate("rprr", "linear-1", "apd-smc", gains=g, control_rate=1000.0, t_end=0.2,
                 dt=5e-4)
    every = 2  # Tc = 1 ms = 2 steps; samples are stored every step
    assert r.t[every] == pytest.approx(1e-3)
    s = (r.dq_ref - r.dq) + g.lam * (r.q_ref - r.q)
    k = np.arange(0, len(r.t) - 1, every)
    jump = r.tau_hat[k + 1] - r.tau_hat[k]
    np.testing.assert_allclose(jump, 1e-3 * g.sigma * s[k], rtol=1e-9, atol=1e-15)
    assert np.abs(jump).max() > 1e-6  # the adaptation acts
    between = r.tau_hat[k[1:]] - r.tau_hat[k[1:] - 1]  # held between the instants
    assert np.all(between == 0.0)


def test_sampled_data_control_sees_the_sensor_noise():
    """At t = 0 the tracking error is zero, so the first held torque is the controller's
    response to the first noise draw alone (APD-SMC, tau_hat = 0)."""
    g = _digital_gains()
    sq, sdq = 1e-3, 1e-2
    r = simulate("rprr", "linear-1", "apd-smc", gains=g, control_rate=1000.0, t_end=0.01,
                 dt=5e-4, noise_q=sq, noise_dq=sdq, seed=5)
    draw = np.random.default_rng(5).normal(0.0, 1.0, (10, 2, 4))[0]
    e, de = -sq * draw[0], -sdq * draw[1]
    u0 = g.kp * e + g.kd * de + g.ks * np.clip((de + g.lam * e) / g.phi, -1.0, 1.0)
    np.testing.assert_allclose(r.u[0], u0, rtol=1e-12)
    assert np.abs(u0).min() > 1e-6


# ------------------------------------------------------------------ recorded outputs
def _independent_torque(robot, r, controller):
    """u at the stored samples, from the result's own arrays and Pinocchio: the closed
    form of each law, computed here (not by the engine's law)."""
    g = r.info.gains
    kp, kd, ks, lam = (np.array(g[k]) for k in ("kp", "kd", "ks", "lam"))
    e, de = r.q_ref - r.q, r.dq_ref - r.dq
    if controller == "computed-torque":
        ddq_ref = r.spec.trajectory.evaluate(r.t)[2] if hasattr(r.spec.trajectory, "evaluate") \
            else make_reference(robot, r.spec.trajectory, "analytic").evaluate(r.t)[2]
        d = robot.model.createData()
        return np.array([pin.rnea(robot.model, d, q, v, a) for q, v, a in
                         zip(r.q, r.dq, ddq_ref + kp * e + kd * de, strict=True)])
    u = kp * e + kd * de
    if controller in ("pd-smc", "apd-smc"):
        u = u + ks * np.clip((de + lam * e) / g["phi"], -1, 1)
    if controller == "apd-smc":
        u = u + r.tau_hat
    if controller == "pd-gravity":
        d = robot.model.createData()
        u = u + np.array([pin.computeGeneralizedGravity(robot.model, d, q) for q in r.q])
    return u


@pytest.mark.parametrize("controller", ["pd", "pd-smc", "apd-smc", "pd-gravity",
                                        "computed-torque"])
@pytest.mark.parametrize("integrator", ["ros2", "rk4"])
def test_the_recorded_torque_is_each_law_s_closed_form_at_the_stored_state(
        rprr, controller, integrator):
    """The result's u is what the kernels integrated; here it is checked against each
    law's closed form evaluated at the stored states, and f against the friction model."""
    gains = sp.default_gains(rprr, controller)
    kw = dict(dt=1e-4, rk4_max_substeps=50) if integrator == "rk4" else {}
    r = simulate(rprr, "linear-1", controller, gains=gains, t_end=0.05, warn=False,
                 integrator=integrator, **kw)
    u = _independent_torque(rprr, r, controller)
    np.testing.assert_allclose(r.u, u, rtol=1e-9, atol=1e-9 * np.abs(u).max())
    np.testing.assert_allclose(r.friction, Friction("dissipative").torque(r.dq), rtol=1e-12,
                               atol=1e-12)
    assert np.abs(r.u).max() > 1e-3


def test_the_recorded_torque_is_clipped_at_the_limit(rrpr):
    r = simulate(rrpr, "linear-2", "pd", torque_limit=5.0, t_end=0.3, warn=False)
    u = _independent_torque(rrpr, r, "pd")
    np.testing.assert_allclose(r.u, np.clip(u, -5.0, 5.0), rtol=1e-9, atol=1e-9)
    assert np.abs(u).max() > 5.0 and np.abs(r.u).max() == 5.0


def test_the_run_time_excludes_compiling_the_kernels(monkeypatch):
    """RunInfo reports the kernels' compile (or load) as compile_s, apart from
    wall_time_s: with a compile that takes 1 s (patched: a cold compile takes tens of
    seconds: benchmarks/bench_report.py --cold times it) the integration's own time stays
    that of the steps."""
    real = Engine.compile

    def slow_compile(self, *args, **kwargs):
        time.sleep(1.0)
        return real(self, *args, **kwargs) + 1.0

    monkeypatch.setattr(Engine, "compile", slow_compile)
    info = simulate("rprr", "linear-1", "pd", t_end=0.05, warn=False).info
    assert info.compile_s >= 1.0
    assert info.wall_time_s < 0.5 * info.compile_s  # the steps of 0.05 s of motion


def test_rk4_equals_a_hand_written_rk4_on_the_held_reference():
    """Classic RK4 written here in numpy on pin.aba, with the held (published) reference
    at dt = h: the midpoints then fall on the reference's jumps, where stages 2 and 3
    take the right limit (MATLAB's rounding) and stage 4 the left limit at the end."""
    import pinocchio as pin

    from scara_pin.sim.options import PUBLISHED_SAMPLE_DT
    robot = sp.load_robot("rprr", gravity=9.8)
    h = PUBLISHED_SAMPLE_DT
    g = sp.design_gains(sp.load_robot("rprr"), bandwidth_hz=1.0, friction=Friction("none"))
    steps = 60
    r = simulate("rprr", "linear-1", "pd", conventions="published", integrator="rk4", dt=h,
                 gains=g, friction="none", t_end=steps * h, warn=False)
    assert r.info.dt == pytest.approx(h) and r.info.substeps == 1
    ref = make_reference(robot, "linear-1", "published")
    model, data = robot.model, robot.model.createData()

    def f(t, y, side):
        q, dq = y[:4], y[4:]
        qd, dqd, _ = (a[0] for a in ref.evaluate([t], side))
        return np.r_[dq, pin.aba(model, data, q, dq, g.kp * (qd - q) + g.kd * (dqd - dq))]

    y = np.r_[r.q[0], r.dq[0]]
    for k in range(steps):
        t = k * h
        k1 = f(t, y, 1)
        k2 = f(t + h / 2, y + h / 2 * k1, 1)
        k3 = f(t + h / 2, y + h / 2 * k2, 1)
        k4 = f(t + h, y + h * k3, -1)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(r.q[-1], y[:4], atol=1e-12)
    np.testing.assert_allclose(r.dq[-1], y[4:], atol=1e-10)


def test_divergence_stops_where_a_component_first_passes_the_limit():
    """The run stops at the first step with a state component beyond DIVERGENCE_LIMIT
    (1e8), so the value it names is finite and a step's growth above 1e8, not an
    overflow to inf or nan many steps later (the study's gains under a 1 kHz hold)."""
    import re

    from scara_pin.engine.fixed_step import DIVERGENCE_LIMIT
    from scara_pin.sim.batch import run_spec

    spec = sp.RunSpec("rprr", "linear-1", "pd", "physical", control_rate=1000.0,
                      gains=THESIS_GAINS, t_end=0.2)
    with pytest.raises(DivergenceError) as caught:
        run_spec(spec)
    value = float(re.search(r"of joint \d = ([-+0-9.e]+|nan|inf)", str(caught.value))[1])
    assert DIVERGENCE_LIMIT < abs(value) < 1e16, value
