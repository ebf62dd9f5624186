"""FK three ways, IK round trips, Jacobian, singularities."""


import numpy as np
import pytest
import yourdfpy

import scara_pin as sp
from scara_pin.dynamics.workspace import joint_space_scan, workspace_scan
from scara_pin.model.kinematics import UnreachableError, singular_elbow_angles
from scara_pin.model.urdf import URDF_DIR

from .conftest import random_states


def test_pinocchio_fk_equals_closed_form(robot, rng):
    q, _ = random_states(robot, rng, 200)
    np.testing.assert_allclose(sp.fk(robot, q), sp.analytic_fk(robot, q), atol=1e-12)


def test_pinocchio_fk_equals_yourdfpy(robot, rng):
    urdf = yourdfpy.URDF.load(str(URDF_DIR / f"scara_{robot.name}.urdf"), load_meshes=False)
    assert list(urdf.actuated_joint_names) == ["joint1", "joint2", "joint3", "joint4"]
    q, _ = random_states(robot, rng, 25)
    for qi in q:
        urdf.update_cfg(qi)
        T = urdf.get_transform("ee", "base_link")
        pose = sp.fk(robot, qi)
        np.testing.assert_allclose(pose[:3], T[:3, 3], atol=1e-12)
        assert np.angle(np.exp(1j * (pose[3] - np.arctan2(T[1, 0], T[0, 0])))) == \
            pytest.approx(0.0, abs=1e-12)


def test_fk_hand_values(rprr, rrpr):
    # Fully stretched along +x at height d0 + d.
    np.testing.assert_allclose(sp.fk(rprr, [0, 0.1, 0, 0]), [0.5, 0, 0.35, 0], atol=1e-14)
    # Elbow at 90 degrees: tool at (L1, L3).
    np.testing.assert_allclose(sp.fk(rrpr, [0, np.pi / 2, -0.05, 0])[:3], [0.25, 0.25, 0.2],
                               atol=1e-14)


@pytest.mark.parametrize("elbow", [1, -1])
def test_ik_round_trip_both_branches(robot, rng, elbow):
    q, _ = random_states(robot, rng, 300)
    p = sp.fk(robot, q)[:, :3]
    keep = np.hypot(p[:, 0], p[:, 1]) > 1e-3  # away from the base axis (theta_e = pi)
    q_ik = sp.ik(robot, p[keep], elbow=elbow, theta4=q[keep, 3])
    np.testing.assert_allclose(sp.fk(robot, q_ik)[:, :3], p[keep], atol=1e-10)
    assert np.all(elbow * np.sin(q_ik[:, robot.elbow_index]) >= -1e-12)


def test_published_frame_mapping_reproduces_the_code_ik(rprr):
    # The code: theta3 = atan2(+sqrt(1 - c^2), c), theta1 = atan2(x, y) - atan2(L3 s3, L1 + L3 c3)
    xc, yc, zc = -0.11, 0.09, 0.20  # Table 5.2, trajectory I start, in the code's frame
    L1 = L3 = 0.25
    c3 = (xc**2 + yc**2 - L1**2 - L3**2) / (2 * L1 * L3)
    t3 = np.arctan2(np.sqrt(1 - c3**2), c3)
    t1 = np.arctan2(xc, yc) - np.arctan2(L3 * np.sin(t3), L1 + L3 * np.cos(t3))
    q = sp.ik(rprr, sp.from_published_frame([xc, yc, zc]))
    np.testing.assert_allclose(q, [t1, zc - 0.25, t3, 0.0], atol=1e-14)
    # ... and the code's FK (x = L3 sin(t1+t3) + L1 sin t1, y = ... cos) in that frame.
    code_fk = [L3 * np.sin(t1 + t3) + L1 * np.sin(t1), L3 * np.cos(t1 + t3) + L1 * np.cos(t1)]
    np.testing.assert_allclose(sp.to_published_frame(sp.fk(rprr, q)[:3])[:2], code_fk,
                               atol=1e-14)
    np.testing.assert_allclose(code_fk, [xc, yc], atol=1e-14)


def test_unreachable_point_is_refused_with_its_coordinates(rprr):
    with pytest.raises(UnreachableError, match=r"0\.6.*outside the annulus"):
        sp.ik(rprr, [0.6, 0.0, 0.3])
    with pytest.raises(UnreachableError, match="stroke"):
        sp.ik(rprr, [0.3, 0.0, 2.0])
    with pytest.raises(sp.ScaraPinError, match="NaN"):
        sp.ik(rprr, [np.nan, 0.0, 0.3])


def test_a_point_given_in_millimetres_is_named_as_such(rprr):
    """Over 100 times the reach: the message says the input is in metres; a point just
    outside the reach gets no such hint."""
    with pytest.raises(UnreachableError, match=r"coordinates are in metres.*millimetres\?"):
        sp.ik(rprr, [110.0, 90.0, 200.0])
    with pytest.raises(UnreachableError) as near:
        sp.ik(rprr, [0.9, 0.0, 0.2])
    assert "millimetres" not in str(near.value)


def test_task_jacobian_against_finite_differences(robot, rng):
    q, _ = random_states(robot, rng, 20)
    h = 1e-6
    for qi in q:
        J = sp.task_jacobian(robot, qi)
        fd = np.empty((4, 4))
        for j in range(4):
            e = np.zeros(4)
            e[j] = h
            diff = sp.analytic_fk(robot, qi + e) - sp.analytic_fk(robot, qi - e)
            diff[3] = np.angle(np.exp(1j * diff[3]))
            fd[:, j] = diff / (2 * h)
        np.testing.assert_allclose(J, fd, atol=1e-8)


def test_det_equals_L1_L3_sin_elbow(robot, rng):
    q, _ = random_states(robot, rng, 100)
    sign = -1.0 if robot.name == "rprr" else 1.0  # column order [t1, d2, t3, t4] for rprr
    expected = sign * 0.25 * 0.25 * np.sin(q[:, robot.elbow_index])
    np.testing.assert_allclose(sp.jacobian_det(robot, q), expected, atol=1e-14)
    np.testing.assert_allclose(sp.manipulability(robot, q), np.abs(expected), atol=1e-9)


def test_singular_set_is_elbow_0_and_pi(robot):
    np.testing.assert_allclose(singular_elbow_angles(robot), [-np.pi, 0.0, np.pi], atol=1e-10)
    scan = joint_space_scan(robot, n_theta1=5, n_elbow=9)
    assert scan.det.shape == (5, 9)
    # det does not depend on theta1 and vanishes on the singular columns
    np.testing.assert_allclose(scan.det, np.broadcast_to(scan.det[0], scan.det.shape), atol=1e-14)
    assert np.all(np.abs(scan.det[:, [0, 4, 8]]) < 1e-14)
    assert np.all(np.isinf(scan.condition[:, 4]) | (scan.condition[:, 4] > 1e12))


def test_workspace_scan(robot):
    scan = workspace_scan(robot, n=21)
    assert scan.reachable.shape == (21, 21)
    assert not scan.reachable[0, 0]            # corner outside the reach
    assert np.isnan(scan.manipulability[0, 0])
    inside = scan.manipulability[scan.reachable]
    assert np.all(np.isfinite(inside)) and inside.max() == pytest.approx(0.0625, rel=0.05)
    assert np.all(scan.mass_eigenvalues[scan.reachable] > 0)


def test_closed_form_position_jacobian_and_bias_equal_pinocchio(robot, rng):
    from scara_pin.model.kinematics import ee_bias_acceleration, position_bias, position_jacobian

    q, dq = random_states(robot, rng, 30)
    cols = [0, robot.elbow_index, robot.prismatic_index]
    Jp = position_jacobian(robot, q)
    bias = position_bias(robot, q, dq)
    for k in range(len(q)):
        np.testing.assert_allclose(Jp[k], sp.task_jacobian(robot, q[k])[:3][:, cols],
                                   atol=1e-14)
        np.testing.assert_allclose(bias[k], ee_bias_acceleration(robot, q[k], dq[k]),
                                   atol=1e-12)


@pytest.mark.parametrize("name", ["rprr", "rrpr"])
def test_ik_round_trip_with_unequal_arm_and_forearm(name, rng):
    """The thesis preset has L1 = L3; a forearm of 0.20 m tells the two apart in the
    elbow's law of cosines (FK by Pinocchio on the URDF built from these lengths)."""
    import dataclasses
    p = sp.get_preset("thesis")
    p = dataclasses.replace(p, forearm=dataclasses.replace(p.forearm, length=0.20))
    robot = sp.load_robot(name, params=p)
    q, _ = random_states(robot, rng, 200)
    pts = sp.fk(robot, q)[:, :3]
    keep = np.hypot(pts[:, 0], pts[:, 1]) > 0.06  # |L1 - L3| = 0.05 m: the inner hole
    q_ik = sp.ik(robot, pts[keep], theta4=q[keep, 3])
    np.testing.assert_allclose(sp.fk(robot, q_ik)[:, :3], pts[keep], atol=1e-10)
