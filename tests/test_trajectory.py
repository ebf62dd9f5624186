"""Trajectories and joint references."""

import warnings

import numpy as np
import pytest

import scara_pin as sp
from scara_pin.core.errors import ScaraPinError
from scara_pin.engine.reference import ReferenceTable
from scara_pin.motion.trajectory import (
    STUDY_TRAJECTORIES,
    SingularPathWarning,
    circle,
    linear,
    make_reference,
    quintic,
)


def test_quintic_boundary_values_and_derivatives():
    s, ds, dds = quintic(np.array([0.0, 1.0, 2.0]), 2.0)
    np.testing.assert_allclose(s, [0, 0.5, 1])
    np.testing.assert_allclose(ds[[0, 2]], 0)
    np.testing.assert_allclose(dds, 0, atol=1e-15)
    t = np.linspace(0.1, 1.9, 7)
    h = 1e-6
    np.testing.assert_allclose(quintic(t, 2)[1], (quintic(t + h, 2)[0] - quintic(t - h, 2)[0])
                               / (2 * h), rtol=1e-7)


def test_study_cases_in_the_code_frame():
    p, _, _, _ = STUDY_TRAJECTORIES["linear-2"].task([0.0, 2.0])
    # the code's x1 = -0.14 (Table 5.2 prints 0.14); the URDF frame swaps x and y
    np.testing.assert_allclose(sp.to_published_frame(p), [[-0.14, 0.26, 0.50], [0.10, 0.10, 0.21]])
    p, _, _, _ = STUDY_TRAJECTORIES["circle-2"].task([0.0, 0.5, 1.0])
    pub = sp.to_published_frame(p)
    # vertical circle x = x0, y = y0 + R cos(2 pi s), z = z0 + R sin(2 pi s)
    np.testing.assert_allclose(pub[:, 0], 0.2)
    np.testing.assert_allclose(pub[0], [0.2, 0.3, 0.2], atol=1e-15)


@pytest.mark.parametrize("name", list(STUDY_TRAJECTORIES))
def test_analytic_reference_against_finite_differences(robot, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularPathWarning)
        ref = make_reference(robot, name)
    t = np.linspace(0.05, 1.95, 9)
    h = 1e-6
    q, dq, ddq = ref.evaluate(t)
    qp, dqp, _ = ref.evaluate(t + h)
    qm, dqm, _ = ref.evaluate(t - h)
    np.testing.assert_allclose(dq, (qp - qm) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(ddq, (dqp - dqm) / (2 * h), atol=1e-5)
    # FK of the reference is the task path
    p, _, _, s = STUDY_TRAJECTORIES[name].task(t)
    np.testing.assert_allclose(sp.fk(robot, q)[:, :3], p, atol=1e-12)
    np.testing.assert_allclose(q[:, 3], 2 * np.pi * s, atol=1e-12)


def test_published_reference_reproduces_the_code(rprr):
    """Re-implementation of the appendix: inverse_4dof_matrix, diff, int32 hold."""
    n = 11
    traj = STUDY_TRAJECTORIES["linear-1"]
    ref = make_reference(rprr, traj, "published", n_samples=n)
    tf, dt = 2.0, 2.0 / (n - 1)
    tspan = np.arange(n) * dt
    r = 10 * (tspan / tf) ** 3 - 15 * (tspan / tf) ** 4 + 6 * (tspan / tf) ** 5
    x = -0.11 + r * (0.15 + 0.11)
    y = 0.09 + r * (0.25 - 0.09)
    z = 0.20 + r * (0.48 - 0.20)
    l1 = l3 = 0.25
    cos3 = (x**2 + y**2 - l1**2 - l3**2) / (2 * l1 * l3)
    a3 = np.arctan2(np.sqrt(1 - cos3**2), cos3)
    a1 = np.arctan2(x, y) - np.arctan2(l3 * np.sin(a3), l1 + l3 * np.cos(a3))
    q = np.column_stack([a1, z - 0.25, a3, 2 * np.pi * r])
    dq = np.diff(q, axis=0) / dt
    dq = np.vstack([dq, dq[-1]])
    np.testing.assert_allclose(ref.samples_q, q, atol=1e-14)
    np.testing.assert_allclose(ref.samples_dq, dq, atol=1e-11)
    # hold: j = int32(t/dt + 1) rounds to nearest, half away from zero (1-based)
    t = np.array([0.0, 0.49 * dt, 0.5 * dt, 0.51 * dt, 3.5 * dt, tf])
    j = np.array([1, 1, 2, 2, 5, n]) - 1
    qd, dqd, _ = ref.evaluate(t)
    np.testing.assert_allclose(qd, q[j], rtol=0, atol=1e-14)  # neighbours differ by > 1e-3
    np.testing.assert_allclose(dqd, dq[j], rtol=0, atol=1e-11)


def test_path_through_the_base_axis_is_refused(rprr):
    traj = linear([-0.2, 0.0, 0.3], [0.2, 0.0, 0.3], name="through-axis")
    with pytest.raises(ScaraPinError, match=r"crosses the elbow singularity at t = 1\.0"):
        make_reference(rprr, traj)


def test_path_leaving_the_workspace_is_refused(rrpr):
    traj = linear([0.3, 0.0, 0.3], [0.6, 0.0, 0.3], name="too-far")
    with pytest.raises(ScaraPinError, match=r"leaves the workspace at t = .* unreachable"):
        make_reference(rrpr, traj)


def test_near_singular_circle_warns_with_closest_approach(rprr):
    """sin(elbow) = 0.466 at the closest point: the manipulability is 47 % of its best,
    below the stated 50 %, and a tool speed needs 1 / 0.466 = 2.1 times the joint rates."""
    with pytest.warns(SingularPathWarning, match=r"closest at t = .* manipulability is 47% "
                                                 r"of its best \(sin\(elbow\) = 0\.466; "
                                                 r"warned below 50%\).* 2\.1 times"):
        make_reference(rprr, "circle-1")


def test_user_circle_and_bad_input(rprr):
    traj = circle([0.3, 0.0, 0.35], 0.05, plane="xy")
    ref = make_reference(rprr, traj)
    q, _, _ = ref.evaluate([0.0])
    np.testing.assert_allclose(sp.fk(rprr, q[0])[:3], [0.35, 0.0, 0.35], atol=1e-12)
    with pytest.raises(ScaraPinError, match="unknown circle plane"):
        circle([0.3, 0, 0.3], 0.05, plane="ab")
    with pytest.raises(ScaraPinError, match="radius"):
        circle([0.3, 0, 0.3], -1)
    with pytest.raises(ScaraPinError, match="unknown trajectory"):
        make_reference(rprr, "spiral")
    with pytest.raises(ScaraPinError, match="duration"):
        linear([0.3, 0, 0.3], [0.3, 0.1, 0.3], duration=0)


@pytest.mark.parametrize("per_sample", [4, 128, 1024])
def test_the_held_reference_s_left_limit_survives_a_fine_table(rprr, per_sample):
    """At h_table = h / per_sample (RK4 with many substeps), every jump of the held
    reference has its left limit (the sample before) and its right value (the one after)
    in the table; between jumps the two agree."""
    ref = make_reference(rprr, "linear-1", "published")
    h = ref.samples_t[1] - ref.samples_t[0]
    table = ReferenceTable(ref, h / per_sample, 0.05)
    i = np.arange(len(table.t))
    on_jump = (i % per_sample) == per_sample // 2  # t = (k - 1/2) h: MATLAB's round-half
    k = (i + per_sample // 2) // per_sample  # the sample that starts at a jump
    right, left = table.right[0], table.left[0]
    np.testing.assert_array_equal(right[on_jump], ref.samples_q[k[on_jump]])
    np.testing.assert_array_equal(left[on_jump], ref.samples_q[k[on_jump] - 1])
    np.testing.assert_array_equal(left[~on_jump], right[~on_jump])
    assert on_jump.sum() >= 20 and np.all(np.any(left[on_jump] != right[on_jump], axis=1))
    t_jump = table.t[on_jump][3]
    np.testing.assert_array_equal(table(t_jump, -1)[0], left[on_jump][3])
    np.testing.assert_array_equal(table(t_jump + 1e-3 * h, -1)[0], right[on_jump][3])


def test_a_joint_trajectory_starting_outside_the_limits_is_refused():
    """Both ends are checked: a start beyond the slider's 0.4 m names q_start."""
    robot = sp.load_robot("rprr")
    bad = sp.joint_trajectory([0.0, 0.5, 0.0, 0.0], [0.0, 0.1, 0.0, 0.0], 1.0)
    with pytest.raises(sp.ScaraPinError, match=r"q_start of joint 2 \(\w+\) = 0.5 is outside"):
        make_reference(robot, bad)
    bad_end = sp.joint_trajectory([0.0, 0.1, 0.0, 0.0], [0.0, -0.5, 0.0, 0.0], 1.0)
    with pytest.raises(sp.ScaraPinError, match=r"q_end of joint 2 \(\w+\) = -0.5 is outside"):
        make_reference(robot, bad_end)
