"""Kinematics: FK (Pinocchio and closed form), analytic IK, the task Jacobian and its
singular elbow angles (the scans over the workspace are in :mod:`scara_pin.dynamics.workspace`).

Frames. The URDF frame has +z joint axes and links along +x at q = 0, so for
``rprr`` (Eq. 3.5 as printed):

    x = L1 cos t1 + L3 cos(t1 + t3),  y = L1 sin t1 + L3 sin(t1 + t3),  z = d0 + d2

(``rrpr``: t2 in place of t3, d3 in place of d2). The published MATLAB code uses
x = L3 sin(t1 + t3) + L1 sin t1, y = L3 cos(t1 + t3) + L1 cos t1 (theta1 from
+y, IK with ``atan2(x, y)``). The two frames differ by the reflection that swaps
x and y; :func:`~scara_pin.model.published_frame.to_published_frame` and
:func:`~scara_pin.model.published_frame.from_published_frame` are that one mapping.

Task coordinates are [x, y, z, yaw] with yaw = t1 + t_elbow + t4 about +z.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..core.errors import ScaraPinError
from ..core.validation import as_float_array, as_state
from .robot import Robot, as_robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Rows of the 6-D frame Jacobian kept in the 4x4 task Jacobian: vx, vy, vz, wz.
TASK_ROWS = (0, 1, 2, 5)


class UnreachableError(ScaraPinError):
    """A target point lies outside the workspace or the joint limits.

    ``index`` is the position of the first such point in the array given to :func:`ik`.
    """

    def __init__(self, message: str, index: int = 0) -> None:
        super().__init__(message)
        self.index = index


# ----------------------------------------------------------------- frame mapping
# ----------------------------------------------------------------- forward kinematics
def fk(robot: Robot, q) -> np.ndarray:
    """End-effector pose [x, y, z, yaw] from Pinocchio's forward kinematics.

    q : (n,) or (N, n) -> (4,) or (N, 4) [m, m, m, rad]; yaw in (-pi, pi].
    robot : Robot from :func:`~scara_pin.model.robot.load_robot` (any robot)
    """
    q = as_state(q, robot.nq, "q")
    m, d, fid = robot.model, robot.data, robot.ee_frame_id

    def one(qi):
        pin.framesForwardKinematics(m, d, qi)
        oMf = d.oMf[fid]
        R = oMf.rotation
        return (*oMf.translation, np.arctan2(R[1, 0], R[0, 0]))

    if q.ndim == 1:
        return np.array(one(q))
    return np.array([one(qi) for qi in q])


def analytic_fk(robot: Robot, q) -> np.ndarray:
    """Closed-form end-effector pose [x, y, z, yaw] of a SCARA topology (Eq. 3.5).

    Derived from the joint tree: the tool axis is at L1 e(t1) + L3 e(t1 + t_e) in
    the plane, the height is d0 + d.

    robot : Robot from :func:`~scara_pin.model.robot.load_robot` (rprr or rrpr)
    q : (n,) or (N, 4) joint positions [rad, m]; the pose is (4,) or (N, 4)
    """
    q = as_state(q, robot.nq, "q")
    p = robot.params
    e, k = robot.elbow_index, robot.prismatic_index
    t1, te, d, t4 = q[..., 0], q[..., e], q[..., k], q[..., 3]
    x = p.L1 * np.cos(t1) + p.L3 * np.cos(t1 + te)
    y = p.L1 * np.sin(t1) + p.L3 * np.sin(t1 + te)
    yaw = np.angle(np.exp(1j * (t1 + te + t4)))
    return np.stack([x, y, p.d0 + d, yaw], axis=-1)


# ----------------------------------------------------------------- inverse kinematics
def ik(robot: Robot, p, *, elbow: int = +1, theta4=0.0) -> np.ndarray:
    """Analytic inverse kinematics of a SCARA topology (Eqs. 3.6-3.9).

    cos t_e = (x^2 + y^2 - L1^2 - L3^2) / (2 L1 L3), sin t_e = elbow sqrt(1 - cos^2),
    t1 = atan2(y, x) - atan2(L3 sin t_e, L1 + L3 cos t_e), d = z - d0, t4 given.

    Parameters
    ----------
    p : (3,) or (N, 3), tool-axis point [x, y, z] in the URDF frame [m].
    elbow : +1 (sin t_e >= 0, the published branch) or -1.
    theta4 : float or (N,), tool angle [rad] (Eq. 3.9 sets 0).

    Returns q : (4,) or (N, 4). Raises UnreachableError naming the first bad point.
    robot : Robot from :func:`~scara_pin.model.robot.load_robot` (rprr or rrpr)
    """
    if elbow not in (1, -1):
        raise ScaraPinError(f"elbow must be +1 or -1, got {elbow!r}")
    robot = as_robot(robot)
    p = as_state(p, 3, "p")
    th4 = as_float_array(theta4, "theta4")
    if not np.all(np.isfinite(th4)):
        raise ScaraPinError(f"theta4 must be finite, got {theta4!r}")
    points = 1 if p.ndim == 1 else len(p)
    if th4.ndim > 1 or th4.ndim == 1 and th4.size not in (1, points):
        raise ScaraPinError(f"theta4 must be one angle [rad] or one per point ({points}), "
                            f"got shape {th4.shape}")
    if np.any(np.abs(p) > 1e3):
        raise ScaraPinError(f"the point {np.atleast_2d(p)[0].tolist()} m is far outside any "
                            "SCARA's reach (|coordinate| > 1 km)")
    par = robot.params
    if par is None:
        raise ScaraPinError("analytic IK is defined for 'rprr' and 'rrpr' only")
    pts = np.atleast_2d(p)
    L1, L3 = par.L1, par.L3
    c = (pts[:, 0] ** 2 + pts[:, 1] ** 2 - L1**2 - L3**2) / (2 * L1 * L3)
    bad = np.abs(c) > 1 + 1e-12
    d = pts[:, 2] - par.d0
    k = robot.prismatic_index
    lo, hi = robot.model.lowerPositionLimit[k], robot.model.upperPositionLimit[k]
    bad_z = (d < lo - 1e-12) | (d > hi + 1e-12)
    if bad.any() or bad_z.any():
        i = int(np.flatnonzero(bad | bad_z)[0])
        r = float(np.hypot(pts[i, 0], pts[i, 1]))
        if bad[i]:
            why = (f"its distance from the base axis is {r:.4f} m, outside the annulus "
                   f"[{abs(L1 - L3):.4f}, {L1 + L3:.4f}] m")
        else:
            why = (f"its height needs a stroke of {d[i]:.4f} m, outside the joint limits "
                   f"[{lo:.3f}, {hi:.3f}] m (z in [{par.d0 + lo:.3f}, {par.d0 + hi:.3f}] m)")
        reach = max(L1 + L3, abs(par.d0) + max(abs(lo), abs(hi)))
        hint = (" (coordinates are in metres: this one is over 100 times the robot's reach; "
                "millimetres?)" if np.abs(pts[i]).max() > 100 * reach else "")
        raise UnreachableError(
            f"point {pts[i].round(6).tolist()} (index {i}) is unreachable: {why}{hint}; "
            "choose a point inside the workspace",
            index=i,
        )
    c = np.clip(c, -1.0, 1.0)
    s = elbow * np.sqrt(1.0 - c**2)
    te = np.arctan2(s, c)
    t1 = np.arctan2(pts[:, 1], pts[:, 0]) - np.arctan2(L3 * s, L1 + L3 * c)
    q = np.empty((len(pts), 4))
    q[:, 0] = t1
    q[:, robot.elbow_index] = te
    q[:, k] = d
    q[:, 3] = np.broadcast_to(th4, (len(pts),))
    return q[0] if p.ndim == 1 else q


# ----------------------------------------------------------------- Jacobians
def task_jacobian(robot: Robot, q) -> np.ndarray:
    """4x4 task Jacobian d[x, y, z, yaw]/dq of the end-effector frame (Pinocchio,
    LOCAL_WORLD_ALIGNED rows vx, vy, vz, wz).

    robot : Robot from :func:`~scara_pin.model.robot.load_robot` (rprr or rrpr)
    q : (n,) or (N, n) joint positions [rad, m]; J is (4, n) or (N, 4, n)
    """
    q = as_state(q, robot.nq, "q")
    m, d, fid = robot.model, robot.data, robot.ee_frame_id
    rows = list(TASK_ROWS)

    def one(qi):
        return pin.computeFrameJacobian(m, d, qi, fid, _LWA)[rows]

    if q.ndim == 1:
        return one(q)
    return np.array([one(qi) for qi in q])


def ee_bias_acceleration(robot: Robot, q, dq) -> np.ndarray:
    """dJ/dt dq for the end-effector position: its classical acceleration at ddq = 0 [m/s^2]."""
    m, d, fid = robot.model, robot.data, robot.ee_frame_id
    pin.forwardKinematics(m, d, q, dq, np.zeros(robot.nv))
    return pin.getFrameClassicalAcceleration(m, d, fid, _LWA).linear.copy()


def position_jacobian(robot: Robot, q) -> np.ndarray:
    """Closed-form d[x, y, z]/d(t1, t_elbow, d) of a SCARA topology, (N, 3, 3).

    With a = t1, b = t1 + t_elbow: columns [-L1 sin a - L3 sin b, L1 cos a + L3 cos b, 0],
    [-L3 sin b, L3 cos b, 0], [0, 0, 1]. Equal to the matching block of
    :func:`task_jacobian` (tested); vectorised for whole trajectories.
    """
    q = np.atleast_2d(as_state(q, robot.nq, "q"))
    p = robot.params
    a = q[:, 0]
    b = a + q[:, robot.elbow_index]
    J = np.zeros((len(q), 3, 3))
    J[:, 0, 1] = -p.L3 * np.sin(b)
    J[:, 1, 1] = p.L3 * np.cos(b)
    J[:, 0, 0] = -p.L1 * np.sin(a) + J[:, 0, 1]
    J[:, 1, 0] = p.L1 * np.cos(a) + J[:, 1, 1]
    J[:, 2, 2] = 1.0
    return J


def position_bias(robot: Robot, q, dq) -> np.ndarray:
    """Closed-form dJ/dt dq of the tool position of a SCARA topology, (N, 3) [m/s^2]:
    -(L1 w1^2 e(a) + L3 (w1 + we)^2 e(b)) in the plane, 0 vertically. Equal to
    :func:`ee_bias_acceleration` (tested)."""
    q = np.atleast_2d(as_state(q, robot.nq, "q"))
    dq = np.atleast_2d(as_state(dq, robot.nv, "dq"))
    p = robot.params
    e = robot.elbow_index
    a, b = q[:, 0], q[:, 0] + q[:, e]
    wa, wb = dq[:, 0], dq[:, 0] + dq[:, e]
    out = np.zeros((len(q), 3))
    out[:, 0] = -p.L1 * wa**2 * np.cos(a) - p.L3 * wb**2 * np.cos(b)
    out[:, 1] = -p.L1 * wa**2 * np.sin(a) - p.L3 * wb**2 * np.sin(b)
    return out


def jacobian_det(robot: Robot, q) -> np.ndarray:
    """det of the 4x4 task Jacobian. For rrpr it equals L1 L3 sin t2 (Eq. 3.10); for
    rprr the column order [t1, d2, t3, t4] gives -L1 L3 sin t3 (same zero set).
    robot : Robot from :func:`~scara_pin.model.robot.load_robot` (rprr or rrpr)
    q : (n,) or (N, n) joint positions [rad or m per joint]
    """
    return np.linalg.det(task_jacobian(robot, q))


def manipulability(robot: Robot, q) -> np.ndarray:
    """Yoshikawa manipulability sqrt(det(J J^T)) of the task Jacobian.

    robot : Robot from :func:`~scara_pin.model.robot.load_robot` (rprr or rrpr)
    q : (n,) or (N, n) joint positions [rad or m per joint]
    """
    J = task_jacobian(robot, q)
    return np.sqrt(np.abs(np.linalg.det(J @ np.swapaxes(J, -1, -2))))


def jacobian_condition(robot: Robot, q) -> np.ndarray:
    """2-norm condition number of the task Jacobian (inf at a singularity)."""
    sv = np.linalg.svd(task_jacobian(robot, q), compute_uv=False)
    with np.errstate(divide="ignore"):
        return sv[..., 0] / sv[..., -1]


# ----------------------------------------------------------------- scans
def elbow_config(robot: Robot, theta1, theta_elbow) -> np.ndarray:
    """Configurations (N, nq) with theta1 and the elbow angle set [rad], the rest 0."""
    q = np.zeros((np.size(theta1), robot.nq))
    q[:, 0] = np.ravel(theta1)
    q[:, robot.elbow_index] = np.ravel(theta_elbow)
    return q


def singular_elbow_angles(robot: Robot, *, samples: int = 721) -> np.ndarray:
    """The elbow angles in [-pi, pi] where det J = 0, found numerically (sign changes of
    det along the elbow angle, refined by Brent's method). Expected: -pi, 0, pi (Eq. 3.11)."""
    from scipy.optimize import brentq  # scipy.optimize costs 0.16 s at every start

    grid = np.linspace(-np.pi, np.pi, samples)
    det = jacobian_det(robot, elbow_config(robot, np.zeros_like(grid), grid))
    scale = np.max(np.abs(det))
    roots = list(grid[np.abs(det) < 1e-12 * scale])  # grid points that are exact roots
    for i in np.flatnonzero(np.sign(det[:-1]) * np.sign(det[1:]) < 0):
        f = lambda t: float(jacobian_det(robot, elbow_config(robot, [0.0], [t]))[0])  # noqa: E731
        roots.append(brentq(f, grid[i], grid[i + 1], xtol=1e-13))
    return np.array(sorted(roots))
