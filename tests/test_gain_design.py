"""The gain rule (scara_pin.design.gain_rule): its guarantee checked on configurations it did
not scan, its friction bound in the engine, and its coupled derivative limit against a
closed form."""

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.core.errors import ScaraPinError
from scara_pin.design.gain_rule import GAIN_MARGIN, derivative_scale, friction_bounds
from scara_pin.design.stability import closed_loop_poles, configurations, stability_map
from scara_pin.dynamics.friction import Friction
from scara_pin.motion.trajectory import joint_trajectory

LAWS = ("pd", "pd-smc", "apd-smc", "pd-gravity")


@pytest.mark.parametrize("name, rate", [("rprr", 4000.0), ("rrpr", 4000.0), ("ur5", 1000.0)])
def test_the_rule_s_gains_are_stable_where_it_did_not_look(name, rate):
    """The rule scans 64 seeded configurations; 48 others (another seed) are stable too,
    at the gains and at the gains times the margin, for every torque law."""
    robot = sp.load_robot(name)
    g = sp.design_gains(robot, control_rate=rate)
    qs = configurations(robot, 48, seed=7)[1 + 3 * robot.nv:]  # the seeded ones only
    margin = g.scaled({k: GAIN_MARGIN for k in ("kp", "kd", "ks", "sigma")})
    for law in LAWS:
        for gains in (g, margin):
            assert stability_map(robot, gains, law, rate, qs=qs).stable, (law, gains.name)


def test_the_rule_says_why_no_gains_exist_for_rrpr_at_1_khz():
    """rrpr's base and elbow couple: stretched out, the elbow's inertia falls to 0.023
    kg m^2, and the 1 kHz hold leaves too little derivative gain for the friction's Kp."""
    with pytest.raises(ScaraPinError, match=r"rrpr, 1000 Hz hold.*damping ratio.*raise "
                                            r"control_rate"):
        sp.design_gains(sp.load_robot("rrpr"), control_rate=1000.0)
    with pytest.raises(ScaraPinError, match="lower bandwidth_hz"):
        sp.design_gains(sp.load_robot("rprr"), control_rate=1000.0, bandwidth_hz=40.0)


def test_kp_holds_the_static_friction_within_the_error_bound():
    """Kp_j >= fs_j / e_j with the plant's fs = k fs = 2 x 5 N m (by hand), e = 0.02 rad or
    0.002 m; and in the engine the tool, stopped by stiction after a small step, stays
    within that bound of its reference."""
    robot = sp.load_robot("rprr")
    g = sp.design_gains(robot, control_rate=4000.0)
    bound = np.array([0.02, 0.002, 0.02, 0.02])
    assert np.all(g.kp >= 10.0 / bound * (1 - 1e-12))
    assert friction_bounds(Friction(), 4)[2].tolist() == [10.0] * 4
    q0 = np.array([0.3, 0.2, 0.8, 0.0])
    q1 = q0 + np.array([0.0, 0.0, 0.0, 0.05])
    r = sp.simulate(robot, joint_trajectory(q0, q1, 0.2), "pd-gravity", gains=g,
                    control_rate=4000.0, t_end=1.0, warn=False)
    assert abs(r.q_ref[-1, 3] - r.q[-1, 3]) <= 10.0 / g.kp[3] + 1e-9


def test_the_coupled_derivative_limit_without_friction_is_the_closed_form():
    """b = 0: dq+ = (I - a T M^-1 D) dq, stable for a < 2 / (T lambda_max(M^-1 D))."""
    robot = sp.load_robot("double_pendulum")
    q = np.array([[0.3, 0.4]])
    D = np.array([2.0, 0.5])
    T = 1e-3
    M = sp.mass_matrix(robot, q[0])
    lam = np.linalg.eigvals(np.linalg.solve(M, np.diag(D))).real.max()
    a = derivative_scale(robot, q, D, np.zeros(2), T)
    assert a == pytest.approx(2.0 / (T * lam), rel=1e-6)


def test_the_viscous_friction_counts_as_damping():
    """Kd = 2 zeta sqrt(Kp I) - b where the hold does not bind: the friction-free rule's
    Kd minus the plant's k b = 3 N m s/rad, joint by joint (continuous control)."""
    robot = sp.load_robot("rprr")
    with_f = sp.design_gains(robot, bandwidth_hz=5.0)
    inertia = np.diagonal(sp.mass_matrix(robot, configurations(robot, 64)),
                          axis1=1, axis2=2).max(axis=0)
    np.testing.assert_allclose(with_f.kd, np.maximum(2 * np.sqrt(with_f.kp * inertia) - 3.0, 0),
                               rtol=1e-9)


def test_computed_torque_places_a_double_pole_at_the_bandwidth():
    """With the exact model, e'' + Kd e' + Kp e = 0 with Kp = w^2, Kd = 2 w (zeta = 1):
    every closed-loop pole at -w (a double pole per joint), by hand."""
    robot = sp.load_robot("rprr")
    w = 2 * np.pi * 5.0
    g = sp.default_gains(robot, "computed-torque", bandwidth_hz=5.0)
    poles = closed_loop_poles(robot, g, "computed-torque", np.array([0.3, 0.1, 0.8, 0.2]),
                              friction=Friction("none"))
    np.testing.assert_allclose(poles.real, -w, rtol=1e-5)
    assert np.abs(poles.imag).max() < 1e-4 * w


def test_the_coupled_inertia_is_the_schur_complement_by_hand():
    """Two joints: with the other joint free, joint 1 meets M11 - M12^2 / M22 (the Schur
    complement), not M11; the rule's inertia_bounds take that, minimised over q."""
    from scara_pin.design.gain_rule import inertia_bounds
    robot = sp.load_robot("double_pendulum")
    qs = np.array([[0.0, 0.0], [0.3, 1.2], [0.0, 2.5]])
    M = sp.mass_matrix(robot, qs)
    schur1 = M[:, 0, 0] - M[:, 0, 1] ** 2 / M[:, 1, 1]
    schur2 = M[:, 1, 1] - M[:, 0, 1] ** 2 / M[:, 0, 0]
    big, eff = inertia_bounds(robot, qs)
    np.testing.assert_allclose(big, [M[:, 0, 0].max(), M[:, 1, 1].max()], rtol=1e-12)
    np.testing.assert_allclose(eff, [schur1.min(), schur2.min()], rtol=1e-10)


def test_a_map_is_stable_only_inside_the_unit_circle():
    from scara_pin.design.stability import StabilityMap
    q = np.zeros((1, 2))
    assert StabilityMap(0.999, q[0], np.array([0.999]), q, 1000.0).stable
    assert not StabilityMap(1.0, q[0], np.array([1.0]), q, 1000.0).stable
    assert not StabilityMap(1.05, q[0], np.array([1.05]), q, 1000.0).stable
    assert StabilityMap(-0.1, q[0], np.array([-0.1]), q, None).stable
    assert not StabilityMap(0.0, q[0], np.array([0.0]), q, None).stable


def test_the_constraint_that_set_each_gain_is_named():
    """Continuous control at 0.5 Hz: every Kp is the friction bound fs / e (I w^2 is far
    below it), the tool's viscous friction alone damps it (Kd 0), the others get the damping
    asked for; at a 4 kHz hold on the actuated rprr the rule's bandwidth is its cap."""
    from scara_pin.design.gain_rule import MAX_BANDWIDTH_FRACTION, limiting_constraints
    robot = sp.load_robot("rprr")
    g = sp.design_gains(robot, bandwidth_hz=0.5)
    why = limiting_constraints(robot, g)
    assert why["kp"] == ["friction bound"] * 4
    assert why["kd"] == ["damping", "damping", "damping", "viscous friction"]
    assert g.kd[3] == 0.0 and np.all(g.kp == np.array([500.0, 5000.0, 500.0, 500.0]))
    actuated = sp.load_robot("rprr", actuators="servo-400-200-100")
    g = sp.design_gains(actuated, control_rate=4000.0)
    why = limiting_constraints(actuated, g, control_rate=4000.0)
    assert g.lam[0] / (2 * np.pi) == pytest.approx(MAX_BANDWIDTH_FRACTION * 4000.0)
    assert why["bandwidth"].startswith("capped at 2 %")
    assert "hold limit" in why["kd"]  # the hold lowers the derivative gains there


def test_the_rule_finds_gains_for_the_actuated_standard_scara_at_1_khz():
    """On the bare plant the rule found no torque gains for rrpr at 1 kHz; with the
    actuators' rotor inertia it does (issue: 'an artefact of the bare plant')."""
    robot = sp.load_robot("rrpr", actuators="servo-400-200-100")
    g = sp.design_gains(robot, control_rate=1000.0)
    assert 5.0 <= g.lam[0] / (2 * np.pi) <= 20.0  # Hz: below the 2 % cap
    assert stability_map(robot, g, "pd", 1000.0).worst < 1.0


def test_the_rules_friction_bounds_carry_each_joints_factor():
    """b, fc, fs per joint are the shared magnitudes times the joint's factor (by hand:
    k b = 3, k fc = 6, k fs = 10 on the study's constants)."""
    k = (1.0, 0.5, 0.25, 0.0)
    b, fc, fs = friction_bounds(Friction("dissipative", joint_scale=k), 4)
    np.testing.assert_allclose(b, 3.0 * np.array(k), rtol=1e-15)
    np.testing.assert_allclose(fc, 6.0 * np.array(k), rtol=1e-15)
    np.testing.assert_allclose(fs, 10.0 * np.array(k), rtol=1e-15)


def test_one_rule_decides_a_runs_gains():
    """resolve_gains, which runs, tune and the report all call: given gains stay (with
    the law's own parameters added); else the study's on a SCARA for a torque law, the
    rule for an acceleration law or on request; a scale is applied last."""
    from scara_pin.design.gain_rule import resolve_gains

    rprr = sp.load_robot("rprr")
    assert resolve_gains(rprr, "pd") is sp.THESIS_GAINS
    assert resolve_gains(rprr, "pd", source="thesis") is sp.THESIS_GAINS
    rule = resolve_gains(rprr, "pd", source="rule", control_rate=2000.0)
    assert rule == sp.default_gains(rprr, "pd", control_rate=2000.0)
    ct = resolve_gains(rprr, "computed-torque")
    assert ct == sp.default_gains(rprr, "computed-torque")
    pid = resolve_gains(rprr, "pid", gains=sp.THESIS_GAINS, gain_scale=(("kp", 2.0),))
    np.testing.assert_array_equal(pid["kp"], 2.0 * sp.THESIS_GAINS.kp)
    np.testing.assert_allclose(pid["ki"], sp.THESIS_GAINS.kp**2 / (10 * sp.THESIS_GAINS.kd))
    with pytest.raises(ScaraPinError, match="takes acceleration gains"):
        resolve_gains(rprr, "computed-torque", source="thesis")
    with pytest.raises(ScaraPinError, match="unknown gain source 'study'"):
        resolve_gains(rprr, "pd", source="study")
    spec = sp.RunSpec("rprr", "linear-1", "pd", control_rate=2000.0)
    assert spec.gains_or_default(rprr) is sp.THESIS_GAINS  # the study's, at any rate
