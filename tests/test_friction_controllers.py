"""Friction and controllers: formulas, signs, and analytic partials vs finite differences."""

import numpy as np
import pytest

from scara_pin.controllers import THESIS_GAINS, Controller, Gains
from scara_pin.friction import Friction, FrictionParams
from scara_pin.params import ScaraPinError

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


@pytest.mark.parametrize("kind", ["pd", "pd-smc", "apd-smc"])
def test_controller_partials_against_finite_differences(kind):
    ctrl = Controller(kind, THESIS_GAINS, torque_limit=None)
    rng = np.random.default_rng(3)
    e, de = rng.normal(0, 1e-3, 4), rng.normal(0, 1e-3, 4)
    th = rng.normal(0, 1, 4) if ctrl.adaptive else None
    u, du_e, du_de, du_th = ctrl.torque_and_partials(e, de, th)
    np.testing.assert_allclose(u, ctrl.torque(e, de, th), rtol=1e-15)
    h = 1e-9
    for j in range(4):
        d = np.zeros(4)
        d[j] = h
        fe = (ctrl.torque(e + d, de, th) - ctrl.torque(e - d, de, th)) / (2 * h)
        fde = (ctrl.torque(e, de + d, th) - ctrl.torque(e, de - d, th)) / (2 * h)
        np.testing.assert_allclose(fe, np.eye(4)[j] * du_e, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(fde, np.eye(4)[j] * du_de, rtol=1e-6, atol=1e-6)
    assert np.all(du_th == (1.0 if ctrl.adaptive else 0.0))


def test_controller_laws_by_hand():
    e, de = np.array([0.01, 0, 0, 0]), np.array([0.0, 1.0, 0, 0])
    g = THESIS_GAINS
    np.testing.assert_allclose(Controller("pd").torque(e, de, None), g.kp * e + g.kd * de)
    # joint 1: s = 100 * 0.01 = 1 > phi -> saturated Ks; joint 2: s = 1 -> Ks
    smc = Controller("pd-smc").torque(e, de, None)
    np.testing.assert_allclose(smc, g.kp * e + g.kd * de + g.ks * np.array([1, 1, 0, 0]))
    ad = Controller("apd-smc")
    np.testing.assert_allclose(ad.adaptation(e, de), 2000 * (de + 100 * e))


def test_torque_limit_clips_and_zeroes_partials():
    ctrl = Controller("pd", THESIS_GAINS, torque_limit=5.0)
    u, du_e, _, _ = ctrl.torque_and_partials(np.array([1.0, 0, 0, 0]), np.zeros(4), None)
    assert u[0] == 5.0 and du_e[0] == 0.0 and du_e[1] == THESIS_GAINS.kp[1]


def test_bad_gains_are_refused():
    with pytest.raises(ScaraPinError, match="NaN"):
        Gains(kp=[1, 2, np.nan, 4], kd=[1] * 4, ks=[1] * 4, lam=[1] * 4, phi=0.2, sigma=1)
    with pytest.raises(ScaraPinError, match=">= 0"):
        THESIS_GAINS.replace(kd=np.array([-1.0, 1, 1, 1]))
    with pytest.raises(ScaraPinError, match="phi"):
        THESIS_GAINS.replace(phi=0.0)
    with pytest.raises(ScaraPinError, match="unknown controller"):
        Controller("pid")


def test_scaled_gains_multiply_only_the_named_gains():
    g = THESIS_GAINS.scaled({"kp": 2.0, "sigma": 0.5})
    np.testing.assert_array_equal(g.kp, 2.0 * THESIS_GAINS.kp)
    np.testing.assert_array_equal(g.kd, THESIS_GAINS.kd)
    assert g.sigma == 0.5 * THESIS_GAINS.sigma and g.phi == THESIS_GAINS.phi
    assert THESIS_GAINS.scaled({}) is THESIS_GAINS
    with pytest.raises(ScaraPinError, match="unknown gain.*name"):
        THESIS_GAINS.scaled({"name": 2.0})
