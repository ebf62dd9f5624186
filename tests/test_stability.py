"""The linearised closed loop: poles against a closed form (one joint, PD on an inertia,
continuous and under zero-order hold), and a configuration the map flags as unstable
does oscillate in the engine."""

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.design.stability import closed_loop_poles, stability_map
from scara_pin.dynamics.friction import Friction
from scara_pin.engine.integrators import DivergenceError
from scara_pin.motion.trajectory import joint_trajectory

I_ZZ = 0.05  # kg m^2 about the joint axis

ONE_JOINT = f"""<?xml version="1.0"?>
<robot name="one_joint">
  <link name="base"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="100" velocity="10"/></joint>
  <link name="arm"><inertial><mass value="1"/><inertia ixx="0.05" iyy="0.05" izz="{I_ZZ}"
    ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>
"""


@pytest.fixture(scope="module")
def one_joint(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "one_joint.urdf"
    path.write_text(ONE_JOINT)
    return sp.load_robot(str(path))


def pd(kp, kd):
    return sp.Gains(kp=[kp], kd=[kd], ks=[0.0], lam=[0.0], phi=1.0, sigma=0.0)


@pytest.mark.parametrize("kp, kd, rate", [(20.0, 1.0, 1000.0), (500.0, 40.0, 1000.0),
                                          (5000.0, 150.0, 1000.0)])
def test_one_joint_pd_poles_against_the_closed_form(one_joint, kp, kd, rate):
    """I ddq = u, u = -Kp q - Kd dq: continuous roots of I s^2 + Kd s + Kp; under a
    zero-order hold of period T, the eigenvalues of Phi - Gamma [Kp, Kd] with
    Phi = [[1, T], [0, 1]] and Gamma = [T^2 / 2I, T / I]."""
    none = Friction("none")
    s = closed_loop_poles(one_joint, pd(kp, kd), "pd", [0.2], friction=none)
    np.testing.assert_allclose(np.sort_complex(s), np.sort_complex(np.roots([I_ZZ, kd, kp])),
                               rtol=1e-9)
    T = 1.0 / rate
    Phi = np.array([[1.0, T], [0.0, 1.0]])
    Gamma = np.array([[T**2 / (2 * I_ZZ)], [T / I_ZZ]])
    z_exact = np.linalg.eigvals(Phi - Gamma @ np.array([[kp, kd]]))
    z = closed_loop_poles(one_joint, pd(kp, kd), "pd", [0.2], control_rate=rate,
                          friction=none)
    np.testing.assert_allclose(np.sort_complex(z), np.sort_complex(z_exact), rtol=1e-9,
                               atol=1e-12)


def test_the_stiffest_one_joint_pd_is_unstable_under_the_hold(one_joint):
    """Kd T / I = 3 > 2: the hold destabilises what is stable in continuous time."""
    none = Friction("none")
    g = pd(5000.0, 150.0)
    assert closed_loop_poles(one_joint, g, "pd", [0.0], friction=none).real.max() < 0
    m = stability_map(one_joint, g, "pd", 1000.0, n=5, friction=none)
    assert not m.stable and m.worst > 1.0


@pytest.fixture(scope="module")
def rrpr_map():
    rrpr = sp.load_robot("rrpr")
    # placed by each joint's largest inertia alone (the rule without its friction and hold)
    gains = sp.design_gains(rrpr, bandwidth_hz=10.0, friction=Friction("none"))
    return rrpr, gains, stability_map(rrpr, gains, "pd-gravity", 1000.0, n=32)


def test_the_map_finds_the_rule_gains_unstable_at_full_reach(rrpr_map):
    """The per-joint rule places the elbow by its largest M22; stretched out, the elbow's
    effective inertia is far smaller, and the 1 kHz hold cannot hold it."""
    _, _, m = rrpr_map
    assert m.worst > 1.5 and abs(m.q[1]) < 0.05  # the elbow of rrpr is joint 2


def test_an_unstable_configuration_oscillates_in_the_engine_and_a_stable_one_holds(rrpr_map):
    rrpr, gains, m = rrpr_map
    bent = m.q.copy()
    bent[1] = 1.2
    assert stability_map(rrpr, gains, "pd-gravity", 1000.0, qs=[bent]).stable

    def hold(q):
        q_start = q + np.array([0.0, 0.0, 0.0, 0.01])
        return sp.simulate(rrpr, joint_trajectory(q_start, q, 0.05), "pd-gravity", gains=gains,
                           control_rate=1000.0, t_end=0.5, friction="none", warn=False)

    stable = hold(bent)
    assert np.abs(stable.q_ref[-1] - stable.q[-1]).max() < 1e-3
    with pytest.raises(DivergenceError, match="controller rate is too low"):
        hold(m.q)  # |z| = 2.3 a sample: grows without bound
