"""Task-space trajectories and the joint references derived from them.

Time scaling (Eq. 5.1): s(t) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T.
Linear path (Eq. 5.2): p = p1 + s (p2 - p1).
Circular path: Eq. 5.3 is garbled as printed (all three rows read x0 + R cos).
The plane of the circle is a parameter; the study cases use the vertical plane
through the centre, in the code's frame: x = x0, y = y0 + R cos(2 pi s),
z = z0 + R sin(2 pi s). That is the best reading of the thesis, not a certainty.
theta4 follows 2 pi s(t) (one tool revolution).

Two joint references:

- ``analytic`` (default): q from the analytic IK, dq and ddq from the task
  Jacobian (dq = Jp^-1 v, ddq = Jp^-1 (a - dJp dq)), exact at any time.
- ``published``: the appendix code's reference: N = 2000 samples on [0, T],
  forward differences (``diff``, last row repeated), and inside the ODE the
  sample j = int32(t / dt + 1) is held (MATLAB rounds to nearest).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..core.errors import ScaraPinError
from ..core.validation import as_vector, choice, positive
from ..model.kinematics import UnreachableError, ik, position_bias, position_jacobian
from ..model.published_frame import from_published_frame
from ..model.robot import Robot, joint_range

REFERENCE_MODES = ("analytic", "published")
#: Peak of the quintic's s''(t) times T^2 (at tau = 1/2 -+ sqrt(3)/6): 10/sqrt(3).
QUINTIC_PEAK_ACCELERATION = 10.0 / np.sqrt(3.0)
#: Longest joint-trajectory duration [s], and the largest peak joint acceleration
#: [rad/s^2 or m/s^2] one may ask for (beyond it the reference overflows or means nothing).
MAX_DURATION_S = 1e7
MAX_JOINT_ACCELERATION = 1e9
#: The planar arm's manipulability, |det J| = L1 L3 |sin(elbow)|, as a share of its best
#: (elbow at a right angle), below which a path is said to pass near the singularity: below
#: half, a tool speed needs joint rates more than twice those of the best posture, growing
#: as 1 / |sin(elbow)|.
NEAR_SINGULAR_SIN = 0.5
#: Elbow conditioning below which a path is refused (joint rates become unbounded).
SINGULAR_SIN = 1e-3


class SingularPathWarning(UserWarning):
    """The path passes near a kinematic singularity."""


def quintic(t, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic time scaling s(t), ds/dt [1/s], d2s/dt2 [1/s^2] (Eq. 5.1); t clipped to [0, T]."""
    tau = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2 / T
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / T**2
    return s, ds, dds


@dataclass(frozen=True)
class LinearPath:
    """Straight segment from ``start`` to ``end`` [m]."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]

    def geometry(self, s: np.ndarray):
        """p(s), dp/ds, d2p/ds2, each (N, 3)."""
        p1, p2 = np.asarray(self.start, float), np.asarray(self.end, float)
        s = np.asarray(s, float)[:, None]
        return p1 + s * (p2 - p1), np.broadcast_to(p2 - p1, s.shape[:1] + (3,)), \
            np.zeros((len(s), 3))


_PLANES = {"yz": (1, 2), "xz": (0, 2), "xy": (0, 1)}


@dataclass(frozen=True)
class CircularPath:
    """Full circle of ``radius`` [m] about ``center`` [m] in ``plane`` ("yz", "xz", "xy").

    p = c + R (cos(2 pi s) e_a + sin(2 pi s) e_b) with (a, b) the plane's axes.
    """

    center: tuple[float, float, float]
    radius: float
    plane: str = "yz"

    def __post_init__(self) -> None:
        choice(self.plane, _PLANES, "circle plane")
        positive(self.radius, "radius")

    def geometry(self, s: np.ndarray):
        a, b = _PLANES[self.plane]
        w = 2 * np.pi * np.asarray(s, float)
        n = len(w)
        p = np.tile(np.asarray(self.center, float), (n, 1))
        d1 = np.zeros((n, 3))
        d2 = np.zeros((n, 3))
        R = self.radius
        p[:, a] += R * np.cos(w)
        p[:, b] += R * np.sin(w)
        d1[:, a] = -2 * np.pi * R * np.sin(w)
        d1[:, b] = 2 * np.pi * R * np.cos(w)
        d2[:, a] = -((2 * np.pi) ** 2) * R * np.cos(w)
        d2[:, b] = -((2 * np.pi) ** 2) * R * np.sin(w)
        return p, d1, d2


@dataclass(frozen=True)
class Trajectory:
    """A task-space path traversed with quintic timing in ``duration`` seconds.

    Parameters
    ----------
    frame : "published" (coordinates in the thesis code's frame, as Tables 5.2 and
        5.10) or "urdf".
    tool_turns : revolutions of theta4 over the motion (theta4 = 2 pi turns s).
    name : a label; path : LinearPath or CircularPath.
    duration : time of the motion [s] (quintic timing, Eq. 5.1)
    """

    name: str
    path: LinearPath | CircularPath
    duration: float = 2.0
    frame: str = "published"
    tool_turns: float = 1.0

    def __post_init__(self) -> None:
        positive(self.duration, "duration")
        choice(self.frame, ("published", "urdf"), "trajectory frame")

    def task(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Tool-axis position, velocity, acceleration (N, 3) in the URDF frame, and s (N,)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, ds, dds = quintic(t, self.duration)
        g, g1, g2 = self.path.geometry(s)
        p, v, a = g, g1 * ds[:, None], g2 * (ds**2)[:, None] + g1 * dds[:, None]
        if self.frame == "published":
            p, v, a = (from_published_frame(x) for x in (p, v, a))
        return p, v, a, s


#: The four study cases, in the code's frame (Tables 5.2 and 5.10; trajectory II's
#: x1 = -0.14 as in the code, where Table 5.2 prints 0.14).
STUDY_TRAJECTORIES: dict[str, Trajectory] = {
    "linear-1": Trajectory("linear-1", LinearPath((-0.11, 0.09, 0.20), (0.15, 0.25, 0.48))),
    "linear-2": Trajectory("linear-2", LinearPath((-0.14, 0.26, 0.50), (0.10, 0.10, 0.21))),
    "circle-1": Trajectory("circle-1", CircularPath((0.12, 0.12, 0.12), 0.2)),
    "circle-2": Trajectory("circle-2", CircularPath((0.2, 0.2, 0.2), 0.1)),
}


def get_trajectory(name: str) -> Trajectory:
    """One of the study trajectories by name."""
    choice(name, STUDY_TRAJECTORIES, "trajectory")
    return STUDY_TRAJECTORIES[name]


def linear(start, end, *, duration: float = 2.0, frame: str = "urdf",
           name: str = "linear") -> Trajectory:
    """A user-defined straight-line trajectory (points [m] in ``frame``).

    start, end : (3,) end points [m] in ``frame``
    duration : time of the motion [s] (quintic timing, Eq. 5.1)
    frame : "urdf" or "published" (the thesis code's)
    name : a label
    """
    return Trajectory(name, LinearPath(tuple(as_vector(start, 3, "start")),
                                       tuple(as_vector(end, 3, "end"))), duration, frame)


def circle(center, radius: float, *, plane: str = "yz", duration: float = 2.0,
           frame: str = "urdf", name: str = "circle") -> Trajectory:
    """A user-defined circular trajectory (centre [m] in ``frame``).

    center : (3,) centre [m] in ``frame``; radius : [m]
    plane : "yz" (vertical, the reading of the study cases), "xz", "xy"
    duration : time of the motion [s] (quintic timing, Eq. 5.1)
    frame : "urdf" or "published"; name : a label
    """
    return Trajectory(name, CircularPath(tuple(as_vector(center, 3, "center")), radius, plane),
                      duration, frame)


@dataclass(frozen=True)
class JointTrajectory:
    """A joint-space quintic from ``q_start`` to ``q_end`` in ``duration`` seconds:
    q(t) = q0 + s(t) (q1 - q0) with the time scaling of Eq. 5.1 (any robot).

    q_start, q_end : (n,) joint positions at the start and the end [rad, m]
    duration : time of the motion [s]
    name : a label
    """

    q_start: tuple[float, ...]
    q_end: tuple[float, ...]
    duration: float = 2.0
    name: str = "joint"

    def __post_init__(self) -> None:
        n = len(np.atleast_1d(self.q_start))
        object.__setattr__(self, "q_start", tuple(as_vector(self.q_start, n, "q_start")))
        object.__setattr__(self, "q_end", tuple(as_vector(self.q_end, n, "q_end")))
        T = positive(self.duration, "duration [s]", high=MAX_DURATION_S)
        object.__setattr__(self, "duration", T)
        with np.errstate(over="ignore", divide="ignore"):
            peak = QUINTIC_PEAK_ACCELERATION * np.abs(np.subtract(self.q_end, self.q_start)) / T**2
        if not np.isfinite(peak).all() or peak.max(initial=0.0) > MAX_JOINT_ACCELERATION:
            raise ScaraPinError(f"a duration of {T:g} s asks for joint accelerations of "
                                f"{peak.max():.3g} (rad or m)/s^2, beyond "
                                f"{MAX_JOINT_ACCELERATION:g}; give a longer duration")

    @property
    def n(self) -> int:
        return len(self.q_start)

    def joint(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, dq, ddq), each (N, n), at times t (N,) [s]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, ds, dds = quintic(t, self.duration)
        q0, dq = np.asarray(self.q_start), np.subtract(self.q_end, self.q_start)
        return q0 + s[:, None] * dq, ds[:, None] * dq, dds[:, None] * dq


@dataclass(frozen=True, eq=False)
class TimedJointTrajectory(JointTrajectory):
    """A joint motion given by samples: times ``t`` (N,) [s] and q, dq, ddq (N, n), held
    at rest at its end; linear interpolation between the samples (a time-optimal
    timing's grid, :func:`scara_pin.motion.timing.time_optimal`). Compared by identity."""

    t: np.ndarray = None
    q: np.ndarray = None
    dq: np.ndarray = None
    ddq: np.ndarray = None

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) < 0):
            raise ScaraPinError("a timed joint trajectory needs increasing sample times")
        for name in ("q", "dq", "ddq"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (len(t), len(self.q_start)) or not np.all(np.isfinite(a)):
                raise ScaraPinError(f"{name} must be finite, shape ({len(t)}, "
                                    f"{len(self.q_start)})")
            object.__setattr__(self, name, a)
        object.__setattr__(self, "t", t)

    def joint(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, dq, ddq) at times t; after the last sample, at rest at its q."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        after = t > self.t[-1]
        out = []
        for a, rest in ((self.q, False), (self.dq, True), (self.ddq, True)):
            x = np.stack([np.interp(t, self.t, a[:, j]) for j in range(a.shape[1])], axis=1)
            if rest:
                x[after] = 0.0
            out.append(x)
        return tuple(out)


def joint_trajectory(q_start, q_end, duration: float = 2.0, *,
                     name: str = "joint") -> JointTrajectory:
    """A joint-space quintic from ``q_start`` to ``q_end`` in ``duration``.

    q_start, q_end : (n,) joint positions at the start and the end [rad, m]
    duration : time of the motion [s]
    name : a label (default "joint")
    """
    q0 = np.atleast_1d(np.asarray(q_start, dtype=float))
    q1 = np.atleast_1d(np.asarray(q_end, dtype=float))
    if q0.shape != q1.shape or q0.ndim != 1:
        raise ScaraPinError(f"q_start and q_end must be vectors of one length, got "
                            f"shapes {q0.shape} and {q1.shape}")
    return JointTrajectory(tuple(q0), tuple(q1), duration, name)


# ------------------------------------------------------------------ joint references
@dataclass(frozen=True)
class Closest:
    """Closest approach of a path to the elbow singularity."""

    t: float
    point: np.ndarray  #: (3,) URDF frame [m]
    sin_elbow: float


#: Times within this many sample spacings of a held reference's jump are on the jump.
JUMP_TOLERANCE = 1e-9


@dataclass(frozen=True)
class JointReference:
    """Joint reference of one robot along one trajectory.

    ``evaluate(t)`` returns (qd, dqd, ddqd), each (N, n), at times t (N,).
    For ``published`` the samples are held as in the code; ``samples`` holds them.
    ``closest`` is the closest approach to the elbow singularity (SCARAs only).
    """

    robot_name: str
    trajectory: Trajectory | JointTrajectory
    mode: str
    elbow: int
    closest: Closest | None
    samples_t: np.ndarray | None = None
    samples_q: np.ndarray | None = None
    samples_dq: np.ndarray | None = None
    _robot: Robot | None = None

    @property
    def duration(self) -> float:
        return self.trajectory.duration

    def evaluate(self, t, side: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(qd, dqd, ddqd) at times t; ``side = -1`` gives the held reference's left limit
        at its jumps (the sample before), whatever the spacing of t."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.mode == "published":
            dt = self.samples_t[1] - self.samples_t[0]
            # MATLAB: j = int32(t/dt + 1), 1-based, round half away from zero. A jump is at
            # t/dt + 1.5 integer; within JUMP_TOLERANCE samples of one, t is on it: the
            # right value is the later sample (up, as MATLAB does), the left limit the
            # earlier one, instead of leaving either to the last bit of t.
            x = t / dt + 1.5
            if side > 0:
                j = np.floor(x + JUMP_TOLERANCE).astype(int) - 1
            else:
                j = np.ceil(x - JUMP_TOLERANCE).astype(int) - 2
            j = np.clip(j, 0, len(self.samples_t) - 1)
            ddq = np.zeros_like(self.samples_q[j])
            return self.samples_q[j], self.samples_dq[j], ddq
        if isinstance(self.trajectory, JointTrajectory):
            return self.trajectory.joint(t)
        return _analytic(self._robot, self.trajectory, t, self.elbow)[:3]


def _analytic(robot: Robot, traj: Trajectory, t: np.ndarray, elbow: int):
    """(q, dq, ddq) at times t: IK, then the position rows of the task Jacobian.

    With Jp the 3x3 block of columns (t1, t_elbow, d): dq = Jp^-1 v and
    ddq = Jp^-1 (a - dJp dq), where dJp dq is the tool's acceleration at ddq = 0
    (:func:`~scara_pin.model.kinematics.position_jacobian` and ``position_bias``, the
    closed forms of Pinocchio's frame Jacobian and classical acceleration, vectorised).
    """
    p, v, a, s = traj.task(t)
    w = 2 * np.pi * traj.tool_turns
    q = ik(robot, p, elbow=elbow, theta4=w * s)
    q[:, 0] = np.unwrap(q[:, 0])
    _, ds, dds = quintic(t, traj.duration)
    cols = [0, robot.elbow_index, robot.prismatic_index]
    Jp = position_jacobian(robot, q)
    dq = np.zeros_like(q)
    dq[:, cols] = np.linalg.solve(Jp, v[..., None])[..., 0]
    dq[:, 3] = w * ds
    ddq = np.zeros_like(q)
    ddq[:, cols] = np.linalg.solve(Jp, (a - position_bias(robot, q, dq))[..., None])[..., 0]
    ddq[:, 3] = w * dds
    return q, dq, ddq


def _sampled(t: np.ndarray, q: np.ndarray):
    """The published code's forward differences (``diff``, last row repeated)."""
    dt = t[1] - t[0]
    dq = np.empty_like(q)
    dq[:-1] = np.diff(q, axis=0) / dt
    dq[-1] = dq[-2]
    return dq


def _joint_reference(robot: Robot, traj: JointTrajectory, mode: str, n_samples: int):
    if traj.n != robot.nq:
        raise ScaraPinError(f"the joint trajectory has {traj.n} joints, {robot.name} has "
                            f"{robot.nq}")
    lo, hi = joint_range(robot.model)
    unset = ~(robot.model.lowerPositionLimit < robot.model.upperPositionLimit)
    lo, hi = np.where(unset, -np.inf, lo), np.where(unset, np.inf, hi)
    for label, q in (("q_start", traj.q_start), ("q_end", traj.q_end)):
        out = np.flatnonzero((np.asarray(q) < lo - 1e-12) | (np.asarray(q) > hi + 1e-12))
        if out.size:
            j = int(out[0])
            raise ScaraPinError(f"{label} of joint {j + 1} ({robot.joint_names[j]}) = "
                                f"{q[j]:g} is outside its limits [{lo[j]:g}, {hi[j]:g}] "
                                f"of {robot.name}")
    if mode == "analytic":
        return JointReference(robot.name, traj, mode, 1, None, _robot=robot)
    t = np.linspace(0.0, traj.duration, n_samples)
    q = traj.joint(t)[0]
    return JointReference(robot.name, traj, mode, 1, None, t, q, _sampled(t, q), _robot=robot)


def make_reference(robot: Robot, trajectory: Trajectory | JointTrajectory | str,
                   mode: str = "analytic", *, elbow: int = +1, n_samples: int = 2000,
                   check_samples: int = 2001, warn: bool = True) -> JointReference:
    """Joint reference of ``robot`` along ``trajectory``.

    A task-space trajectory (SCARAs only): refuses (ScaraPinError, naming the time
    and point) a path that leaves the workspace or crosses the elbow singularity
    (|sin t_e| < 1e-3, where the joint rates become unbounded); warns
    (SingularPathWarning) with the closest approach when it passes near one
    (|sin t_e| < 0.5). A :class:`JointTrajectory` (any robot): its end points must lie
    in the joint limits.
    """
    choice(mode, REFERENCE_MODES, "reference mode")
    if isinstance(trajectory, JointTrajectory):
        return _joint_reference(robot, trajectory, mode, n_samples)
    if not robot.is_scara:
        raise ScaraPinError(f"task-space trajectories are defined for rprr and rrpr; for "
                            f"{robot.name} use joint_trajectory(q_start, q_end, duration)")
    traj = get_trajectory(trajectory) if isinstance(trajectory, str) else trajectory
    T = traj.duration
    t_check = np.linspace(0.0, T, check_samples)
    p_check = traj.task(t_check)[0]
    try:
        q_check = ik(robot, p_check, elbow=elbow)
    except UnreachableError as exc:
        raise ScaraPinError(
            f"trajectory {traj.name!r} leaves the workspace at t = {t_check[exc.index]:.4f} s: "
            f"{exc}"
        ) from None
    sin_e = np.sin(q_check[:, robot.elbow_index])
    k = int(np.argmin(np.abs(sin_e)))
    closest = Closest(float(t_check[k]), p_check[k], float(sin_e[k]))
    crossing = np.flatnonzero(np.abs(sin_e) < SINGULAR_SIN)
    if crossing.size:
        i = int(crossing[0])
        raise ScaraPinError(
            f"trajectory {traj.name!r} crosses the elbow singularity at t = {t_check[i]:.4f} s, "
            f"point {np.round(p_check[i], 4).tolist()} m (sin(elbow) = {sin_e[i]:.2e}); the "
            "joint rates are unbounded there: move the path away from the base axis and the "
            "outer workspace boundary"
        )
    if warn and abs(closest.sin_elbow) < NEAR_SINGULAR_SIN:
        warnings.warn(
            f"trajectory {traj.name!r} on {robot.name} passes near the elbow singularity: "
            f"closest at t = {closest.t:.3f} s, point {np.round(closest.point, 4).tolist()} m, "
            f"where the manipulability is {abs(closest.sin_elbow):.0%} of its best "
            f"(sin(elbow) = {closest.sin_elbow:.3f}; warned below {NEAR_SINGULAR_SIN:.0%}): "
            f"a tool speed there needs joint rates up to {1 / abs(closest.sin_elbow):.1f} "
            "times those at a right-angled elbow",
            SingularPathWarning, stacklevel=2,
        )
    if mode == "analytic":
        return JointReference(robot.name, traj, mode, elbow, closest, _robot=robot)
    t = np.linspace(0.0, T, n_samples)
    p, _, _, s = traj.task(t)
    q = ik(robot, p, elbow=elbow, theta4=0.0)
    q[:, 3] = 2 * np.pi * traj.tool_turns * s
    dq = _sampled(t, q)
    if np.any(np.abs(np.diff(q[:, 0])) > np.pi):
        warnings.warn(f"published reference of {traj.name!r}: theta1 wraps by 2 pi (atan2), "
                      "as it would in the code", SingularPathWarning, stacklevel=2)
    return JointReference(robot.name, traj, mode, elbow, closest, t, q, dq, _robot=robot)
