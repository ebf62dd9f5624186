"""Friction and controllers: formulas, signs, and analytic partials vs finite differences."""

import json

import numpy as np
import pytest

import scara_pin as sp
from scara_pin import control
from scara_pin.control.controller import THESIS_GAINS, Controller, Gains
from scara_pin.core.errors import ScaraPinError
from scara_pin.dynamics.friction import Friction, FrictionParams

V = np.array([-3.0, -0.2, 0.4, 150.0])


def test_published_friction_formula_as_in_the_code():
    p = FrictionParams()
    f = Friction("published", p).torque(V)
    expected = 2 * (-(3 + (5 - 3) * np.exp(-((V / 100) ** 2))) * np.sign(V) + 1.5 * V)
    np.testing.assert_allclose(f, expected, rtol=1e-15)


def test_published_sign_adds_energy_at_low_speed_dissipative_never_does():
    v = np.array([0.1, -0.5, 1.0, -2.0])
    power_pub = -Friction("published").torque(v) * v  # power of the plant's -f
    power_dis = -Friction("dissipative").torque(v) * v
    assert np.all(power_pub > 0)
    assert np.all(power_dis < 0)


@pytest.mark.parametrize("model", ["published", "dissipative"])
@pytest.mark.parametrize("eps", [None, 0.05])
def test_friction_derivative_against_finite_differences(model, eps):
    fr = Friction(model, FrictionParams(), eps)
    h = 1e-7
    fd = (fr.torque(V + h) - fr.torque(V - h)) / (2 * h)
    np.testing.assert_allclose(fr.derivative(V), fd, rtol=1e-6, atol=1e-6)


def test_unknown_friction_model():
    with pytest.raises(ScaraPinError, match="unknown friction model"):
        Friction("coulomb")


LAW_KEYS = ("u", "du_de", "du_dde", "du_dx", "dx_dt", "dxdot_de", "dxdot_dde")


@pytest.mark.parametrize("kind", sp.CONTROLLERS)
def test_every_law_s_partials_against_finite_differences(kind):
    """The compiled law of every registered controller: its partials against central
    differences of its own u and state rate."""
    rng = np.random.default_rng(3)
    e, de = rng.normal(0, 1e-3, 4), rng.normal(0, 1e-3, 4)
    x, vd = rng.normal(0, 1, 4), rng.normal(0, 0.5, 4)
    g = THESIS_GAINS
    out = control.evaluate(kind, g, e, de, x, vd)
    h = 1e-7  # the laws are piecewise linear: central differences are exact off the kinks

    def diff(key, **shift):
        args = {"e": e, "de": de, "x": x}
        plus = {k: v + shift.get(k, 0.0) for k, v in args.items()}
        minus = {k: v - shift.get(k, 0.0) for k, v in args.items()}
        return (control.evaluate(kind, g, vd=vd, **plus)[key]
                - control.evaluate(kind, g, vd=vd, **minus)[key]) / (2 * h)

    for var, du, dr in (("e", "du_de", "dxdot_de"), ("de", "du_dde", "dxdot_dde"),
                        ("x", "du_dx", None)):
        np.testing.assert_allclose(diff("u", **{var: h}), out[du], rtol=1e-6, atol=1e-6)
        if dr:
            np.testing.assert_allclose(diff("dx_dt", **{var: h}), out[dr], rtol=1e-6,
                                       atol=1e-6)
    if not control.get(kind).stateful:
        assert not np.any([out[k] for k in LAW_KEYS[3:]])


def test_controller_laws_by_hand():
    e, de = np.array([0.01, 0, 0, 0]), np.array([0.0, 1.0, 0, 0])
    g = THESIS_GAINS
    np.testing.assert_allclose(control.evaluate("pd", g, e, de)["u"], g.kp * e + g.kd * de)
    # joint 1: s = 100 * 0.01 = 1 > phi -> saturated Ks; joint 2: s = 1 -> Ks
    smc = control.evaluate("pd-smc", g, e, de)["u"]
    np.testing.assert_allclose(smc, g.kp * e + g.kd * de + g.ks * np.array([1, 1, 0, 0]))
    x = np.array([1.0, -2.0, 3.0, 0.5])
    ad = control.evaluate("apd-smc", g, e, de, x)
    np.testing.assert_allclose(ad["u"], smc + x)
    np.testing.assert_allclose(ad["dx_dt"], 2000 * (de + 100 * e))


def test_an_unknown_controller_is_named_with_the_known_ones():
    with pytest.raises(ScaraPinError, match="unknown controller 'pdi'.*pd-smc"):
        control.evaluate("pdi", THESIS_GAINS, np.zeros(4), np.zeros(4))


def test_bad_gains_are_refused():
    with pytest.raises(ScaraPinError, match="NaN"):
        Gains(kp=[1, 2, np.nan, 4], kd=[1] * 4, ks=[1] * 4, lam=[1] * 4, phi=0.2, sigma=1)
    with pytest.raises(ScaraPinError, match=">= 0"):
        THESIS_GAINS.replace(kd=np.array([-1.0, 1, 1, 1]))
    with pytest.raises(ScaraPinError, match="phi"):
        THESIS_GAINS.replace(phi=0.0)
    with pytest.raises(ScaraPinError, match="unknown controller"):
        Controller("pdi")


def test_scaled_gains_multiply_only_the_named_gains():
    g = THESIS_GAINS.scaled({"kp": 2.0, "sigma": 0.5})
    np.testing.assert_array_equal(g.kp, 2.0 * THESIS_GAINS.kp)
    np.testing.assert_array_equal(g.kd, THESIS_GAINS.kd)
    np.testing.assert_array_equal(g.sigma, 0.5 * THESIS_GAINS.sigma)
    np.testing.assert_array_equal(g.phi, THESIS_GAINS.phi)
    assert THESIS_GAINS.scaled({}) is THESIS_GAINS
    with pytest.raises(ScaraPinError, match="unknown gain.*name"):
        THESIS_GAINS.scaled({"name": 2.0})


def test_phi_and_sigma_act_per_joint():
    """A joint's own boundary layer and adaptation rate: the law by hand, joint by joint."""
    phi, sigma = np.array([0.1, 0.2, 0.4, 0.8]), np.array([10.0, 20.0, 30.0, 40.0])
    g = THESIS_GAINS.replace(phi=phi, sigma=sigma)
    e, de = np.full(4, 1e-3), np.zeros(4)
    s = de + g.lam * e  # 0.1 rad/s on every joint
    out = control.evaluate("apd-smc", g, e, de)
    np.testing.assert_allclose(out["u"], g.kp * e + g.ks * np.clip(s / phi, -1, 1))
    np.testing.assert_allclose(out["dx_dt"], sigma * s)


def test_a_gains_file_with_one_phi_and_sigma_still_loads(tmp_path):
    """Files written before phi and sigma were per joint hold one number each; on rprr
    (joint 2 a slider) that one unit is read for every joint."""
    units = ("rad", "m", "rad", "rad")
    doc = json.loads(THESIS_GAINS.to_json(joint_units=units))
    doc.update(phi=0.2, sigma=2000.0)
    doc["units"].update(phi="rad/s", sigma="N m/rad")
    (tmp_path / "old.json").write_text(json.dumps(doc))
    g = Gains.load(tmp_path / "old.json", joint_units=units)
    np.testing.assert_array_equal(g.phi, np.full(4, 0.2))
    np.testing.assert_array_equal(g.sigma, np.full(4, 2000.0))
    doc["phi"] = [0.2] * 4  # per joint, in rad/s on the slider too: refused
    (tmp_path / "new.json").write_text(json.dumps(doc))
    with pytest.raises(ScaraPinError, match="'phi' is given in 'rad/s'.*m/s"):
        Gains.load(tmp_path / "new.json", joint_units=units)


def test_scaling_friction_scales_every_force_by_hand():
    p = FrictionParams().scaled(2.0)
    assert (p.b, p.fc, p.fs, p.ft, p.factor) == (3.0, 6.0, 10.0, 100.0, 2.0)
    # at rest-breaking speed the plant's force doubles too: k (fs) sign(v) at v -> 0+
    v = np.array([1e-9])
    assert Friction("dissipative", p).torque(v)[0] == pytest.approx(
        2 * Friction("dissipative").torque(v)[0], rel=1e-9)


def test_per_joint_friction_factors_scale_each_joint_by_hand():
    """f_j = k_j f(dq_j): the library's torque and derivative by hand, and the engine's
    recorded friction of a run equal to Friction.torque at the stored velocities, joint by
    joint (so a factor reaches the compiled step and each joint its own)."""
    scale = (1.0, 0.5, 0.25, 0.0)
    fr = Friction("dissipative", joint_scale=scale)
    v = np.array([[0.3, -0.2, 1.5, 4.0], [-2.0, 0.01, -0.7, -3.0]])
    base = Friction("dissipative")
    np.testing.assert_allclose(fr.torque(v), base.torque(v) * np.array(scale), rtol=1e-15)
    np.testing.assert_allclose(fr.derivative(v), base.derivative(v) * np.array(scale),
                               rtol=1e-15)
    run = sp.simulate("rprr", "linear-1", "pd-gravity", friction=fr, t_end=0.2, dt=1e-3)
    np.testing.assert_allclose(run.friction, fr.torque(run.dq), rtol=1e-12, atol=1e-12)
    assert np.all(run.friction[:, 3] == 0.0) and np.abs(run.friction[:, 0]).max() > 1.0
    same = sp.simulate("rprr", "linear-1", "pd-gravity", t_end=0.2, dt=1e-3,
                       friction=Friction("dissipative", joint_scale=(1.0,) * 4))
    plain = sp.simulate("rprr", "linear-1", "pd-gravity", t_end=0.2, dt=1e-3,
                        friction="dissipative")
    np.testing.assert_array_equal(same.q, plain.q)


def test_friction_sized_to_the_actuators_by_hand():
    """Each joint's factor is its actuator's rated torque over the base's."""
    from scara_pin.dynamics.friction import sized_to_actuators
    robot = sp.load_robot("rrpr", actuators="servo-400-200-100")
    fr = sized_to_actuators(Friction("dissipative"), robot.actuators)
    rated = [a.rated_torque for a in robot.actuators]
    np.testing.assert_allclose(fr.joint_scale, np.array(rated) / rated[0], rtol=1e-15)
    assert fr.joint_scale[0] == 1.0 and fr.joint_scale[3] < 0.1  # the tool's small motor
    assert "13 %" in fr.source
    with pytest.raises(sp.ScaraPinError, match="3 joint factors for a robot of 4"):
        Friction("dissipative", joint_scale=(1.0, 1.0, 1.0)).scales(4)
    with pytest.raises(sp.ScaraPinError, match=r"joint_scale\[1\]"):
        Friction("dissipative", joint_scale=(1.0, -1.0))


def test_a_run_with_a_friction_object_saves_and_loads_its_spec(tmp_path):
    """A friction given as an object (per-joint factors, smoothing) is written whole with
    the result and read back to the same spec, not as its model's name alone."""
    fr = Friction("dissipative", joint_scale=(1.0, 0.5, 0.25, 0.1), smooth_eps=0.05,
                  source="by hand")
    run = sp.simulate("rprr", "linear-1", "pd", friction=fr, t_end=0.05, dt=1e-3)
    path = run.save(tmp_path / "run.npz")
    back = sp.SimulationResult.load(path)
    assert back.spec is not None and back.spec.friction == fr and back.spec == run.spec
