"""The controller's model is not the plant: a model-based law uses the nominal robot
(no payload, nominal parts) unless the run says otherwise."""

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.core.errors import ScaraPinError
from scara_pin.motion.trajectory import joint_trajectory
from scara_pin.sweeps.scenario import SWEEP_PARAMETERS

G = 9.81


def hold(name, payload, **kw):
    """pd-gravity holding a still configuration for 3 s, no friction: the steady state."""
    robot = sp.load_robot(name)
    gains = sp.default_gains(robot, "pd-gravity")
    q0 = np.array([0.3, 0.1, 1.0, 0.0]) if name == "rprr" else np.array([0.3, 1.0, 0.1, 0.0])
    r = sp.simulate(name, joint_trajectory(q0, q0, 0.1), "pd-gravity", payload=payload,
                    gains=gains, t_end=3.0, friction="none", warn=False, **kw)
    slider = robot.joint_units.index("m")
    return r, (r.q_ref - r.q)[-1], slider, gains.kp[slider]


@pytest.mark.parametrize("name", ["rprr", "rrpr"])
def test_an_unmodelled_payload_sags_the_slider_by_m_g_over_kp(name):
    """G(q) of the nominal model compensates the arm, not the unmodelled 2 kg: the
    slider settles m g / Kp low, and the other joints do not move."""
    r, e, slider, kp = hold(name, 2.0)
    np.testing.assert_allclose(e[slider], 2.0 * G / kp, rtol=1e-6)
    np.testing.assert_allclose(np.delete(e, slider), 0.0, atol=1e-9)
    assert r.info.nominal == {"source": name, "payload_kg": 0.0, "mass_scale": {}}


@pytest.mark.parametrize("how", [{"nominal_payload": 2.0},
                                 {"nominal": sp.load_robot("rprr", payload=2.0)}])
def test_a_modelled_payload_is_compensated(how):
    _, e, slider, _ = hold("rprr", 2.0, **how)
    assert abs(e[slider]) < 1e-9


def test_a_nominal_mass_scale_is_the_model_s_not_the_plant_s():
    """The plant's tool is nominal; the model believes it 1.5x heavier: the slider is
    pushed up by the 0.5 x m_tool g the model adds."""
    tool = sp.get_preset("thesis").tool.mass
    _, e, slider, kp = hold("rprr", 0.0, nominal_mass_scale={"tool": 1.5})
    np.testing.assert_allclose(e[slider], -0.5 * tool * G / kp, rtol=1e-6)


def test_the_nominal_model_is_a_sweep_parameter_and_bad_ones_are_refused():
    assert SWEEP_PARAMETERS["nominal_payload"](1.0) == 1.0
    assert SWEEP_PARAMETERS["nominal_mass_scale.tool"](2.0) == 2.0
    spec = sp.RunSpec.from_params({"controller": "pd-gravity", "nominal_mass_scale.tool": 2.0})
    assert spec.nominal_mass_scale == (("tool", 2.0),)
    with pytest.raises(ScaraPinError, match="nominal model has 6 joints"):
        sp.simulate("rprr", "linear-1", "pd-gravity", nominal=sp.load_robot("ur5"),
                    t_end=0.01)
    with pytest.raises(ScaraPinError, match="give nominal=<Robot> instead"):
        sp.simulate("ur5", joint_trajectory(np.zeros(6), np.ones(6) * 0.1, 0.5),
                    "pd-gravity", nominal_payload=1.0, t_end=0.01)
