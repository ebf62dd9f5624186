"""Time-optimal timing of a joint path under the actuators' torque and speed limits, by
TOPP-RA (``toppra``), with the torque from Pinocchio's RNEA (the armature included)
plus the plant's friction, and verified by replaying the timing through inverse dynamics.

The path q(s), s in [0, 1], is a cubic spline through the waypoints (toppra's
``SplineInterpolator``). The constraints, per joint j:

    ``|dq_j| <= v'_j``,    ``|rnea(q, dq, ddq)_j + k fc sign(dq_j)| <= tau_j - k b v'_j``

with the plant's friction (:class:`~scara_pin.dynamics.friction.Friction`): its Coulomb part is
toppra's ``fs_coef``. Its viscous part k b dq is first order in the path speed, which
TOPP-RA's second-order form (A sdd + B sd^2 + C) cannot hold, so it is reserved from the
torque limit at the speed bound v'_j = min(v_j, tau_j / (2 k b)) (at most half the
limit; a joint whose friction would take more is slowed). Hence, at every grid point,
``|rnea + friction| <= tau_j``. The motion starts and ends at rest. No optimiser of our own:
toppra solves the parametrisation, and :func:`replay` checks it with the full friction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import toppra
import toppra.algorithm as algo
import toppra.constraint as constraint

from ..core.errors import ScaraPinError
from ..dynamics.friction import Friction, or_dissipative
from ..model.actuators import joint_limits
from .trajectory import TimedJointTrajectory

#: A replayed torque or speed may exceed its limit by this fraction (the solver's grid).
LIMIT_TOLERANCE = 0.02
#: A limit counts as active where it is used to at least this fraction.
ACTIVE = 0.98
#: Path grid points of the solver.
GRIDPOINTS = 1000


@dataclass(frozen=True)
class TimedMotion:
    """A timed rest-to-rest motion along a path.

    t (N,) [s] at the solver's grid points; q, dq, ddq (N, n) [rad, m; /s; /s^2] there
    (dq = q'(s) sd, ddq = q'(s) sdd + q''(s) sd^2); tau (N, n) the replayed joint torque
    [N m, N] (inverse dynamics with armature, plus the plant's full friction)
    duration [s]; torque_limit, speed_limit (n,) the limits it was timed under
    limited_by : the active limits, (joint 1-based, "torque" or "speed", time [s], used)
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    duration: float
    torque_limit: np.ndarray
    speed_limit: np.ndarray
    limited_by: list

    @property
    def peak_torque_fraction(self) -> np.ndarray:
        """``max_t |tau_j| / tau_limit_j`` per joint."""
        return np.abs(self.tau).max(axis=0) / self.torque_limit

    @property
    def peak_speed_fraction(self) -> np.ndarray:
        return np.abs(self.dq).max(axis=0) / self.speed_limit

    def as_trajectory(self, name: str = "time-optimal") -> TimedJointTrajectory:
        """This motion as a joint reference that ``simulate`` can track."""
        return TimedJointTrajectory(tuple(self.q[0]), tuple(self.q[-1]), self.duration, name,
                                    self.t, self.q, self.dq, self.ddq)

    def energy(self) -> float:
        """The integral of ``sum_j |tau_j dq_j|`` dt [J]."""
        power = np.abs(self.tau * self.dq).sum(axis=1)
        return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(self.t)))


def inverse_dynamics(robot):
    """tau(q, dq, ddq): RNEA of ``robot``'s model, the armature included."""
    model, data = robot.model, robot.model.createData()

    def inv_dyn(q, dq, ddq):
        return pin.rnea(model, data, np.asarray(q, float), np.asarray(dq, float),
                        np.asarray(ddq, float))
    return inv_dyn


def replay(robot, friction: Friction, q, dq, ddq) -> np.ndarray:
    """The joint torques the timed motion takes: RNEA + the plant's friction torque
    (:meth:`Friction.torque`, its full model), sample by sample."""
    inv = inverse_dynamics(robot)
    return np.array([inv(a, b, c) + friction.torque(b) for a, b, c in zip(q, dq, ddq,
                                                                        strict=True)])


def time_optimal(robot, waypoints, *, friction: Friction | None = None,
                 torque_limit=None, speed_limit=None,
                 gridpoints: int = GRIDPOINTS) -> TimedMotion:
    """The fastest rest-to-rest timing of the joint path through ``waypoints`` (N, n)
    under the actuators' limits (``robot.actuators``, or ``torque_limit`` and
    ``speed_limit`` per joint), verified by replaying it (see the module docstring).

    robot : Robot (its ``actuators`` give the limits unless given here)
    waypoints : (N, n) the joint path [rad, m], splined through
    friction : the plant's friction (default: the study's, dissipative)
    torque_limit, speed_limit : per joint [N m, N; rad/s, m/s], instead of the actuators'
    gridpoints : the solver's grid over the path

    Raises ScaraPinError when no timing exists (a limit below what the path needs at
    rest, e.g. a payload no actuator can hold), naming the joint.
    """
    waypoints = np.asarray(waypoints, dtype=float)
    if waypoints.ndim != 2 or waypoints.shape[1] != robot.nv or len(waypoints) < 2:
        raise ScaraPinError(f"waypoints must be (N >= 2, {robot.nv}), got {waypoints.shape}")
    if not np.all(np.isfinite(waypoints)):
        raise ScaraPinError("waypoints must be finite")
    friction = or_dissipative(friction)
    if robot.actuators:
        _, tau_lim, v_lim = joint_limits(robot.actuators)
    else:
        tau_lim = v_lim = None
    tau_lim = tau_lim if torque_limit is None else np.broadcast_to(
        np.asarray(torque_limit, float), (robot.nv,)).copy()
    v_lim = v_lim if speed_limit is None else np.broadcast_to(
        np.asarray(speed_limit, float), (robot.nv,)).copy()
    if tau_lim is None or v_lim is None:
        raise ScaraPinError(f"{robot.name} has no actuators: load it with actuators=NAME "
                            "(sp.ACTUATOR_SETS) or give torque_limit and speed_limit")
    # a payload no actuator can hold: gravity alone at the start already exceeds a limit
    hold = np.abs(inverse_dynamics(robot)(waypoints[0], np.zeros(robot.nv),
                                          np.zeros(robot.nv)))
    if np.any(hold > tau_lim):
        j = int(np.argmax(hold / tau_lim))
        raise ScaraPinError(f"joint {j + 1} needs {hold[j]:.4g} to hold the robot at rest, "
                            f"above its limit {tau_lim[j]:.4g} [N m or N]: lighten the "
                            "payload or choose a stronger actuator set")
    chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))]
    if chord[-1] <= 0:
        raise ScaraPinError("the path has zero length")
    keep = np.r_[True, np.diff(chord) > 1e-12]
    s = chord[keep] / chord[-1]
    path = toppra.SplineInterpolator(s, waypoints[keep])
    kb, coulomb, _ = friction.magnitudes()  # the Stribeck hump (fs - fc) is not timed
    v_use = np.minimum(v_lim, tau_lim / (2 * kb)) if kb > 0 else v_lim
    tau_use = tau_lim - kb * v_use
    pc_vel = constraint.JointVelocityConstraint(np.c_[-v_use, v_use])
    pc_tau = constraint.JointTorqueConstraint(inverse_dynamics(robot),
                                              np.c_[-tau_use, tau_use],
                                              np.full(robot.nv, coulomb))
    grid = np.linspace(0, 1, gridpoints)
    instance = algo.TOPPRA([pc_vel, pc_tau], path, gridpoints=grid,
                           parametrizer="ParametrizeConstAccel")
    if instance.compute_trajectory(0.0, 0.0) is None:
        raise ScaraPinError("TOPP-RA finds no timing within the limits: a joint's torque "
                            "limit is below what the path needs at some point")
    # the solver's own solution on its grid: x = sd^2 and u = sdd, x_{i+1} = x_i + 2 u_i ds
    sd = np.maximum(instance.problem_data.sd_vec, 0.0)
    sdd = np.r_[instance.problem_data.sdd_vec, instance.problem_data.sdd_vec[-1]]
    ds = np.diff(grid)
    with np.errstate(divide="ignore"):
        dt = np.where(sd[:-1] + sd[1:] > 0, 2 * ds / (sd[:-1] + sd[1:]), 0.0)
    t = np.r_[0.0, np.cumsum(dt)]
    q, q1, q2 = path(grid), path(grid, 1), path(grid, 2)
    dq = q1 * sd[:, None]
    ddq = q1 * sdd[:, None] + q2 * (sd**2)[:, None]
    tau = replay(robot, friction, q, dq, ddq)
    motion = TimedMotion(t, q, dq, ddq, tau, float(t[-1]), tau_lim, v_lim,
                         active_limits(t, tau, dq, tau_lim, v_lim))
    over = np.maximum(motion.peak_torque_fraction, motion.peak_speed_fraction)
    if np.any(over > 1 + LIMIT_TOLERANCE):
        j = int(np.argmax(over))
        raise ScaraPinError(f"the timed motion exceeds joint {j + 1}'s limit by "
                            f"{100 * (over[j] - 1):.1f} % on replay (tolerance "
                            f"{100 * LIMIT_TOLERANCE:g} %)")
    return motion


def active_limits(t, tau, dq, tau_lim, v_lim) -> list:
    """Where a limit is used to at least :data:`ACTIVE` of it: (joint, kind, first time,
    largest fraction), ordered by first time."""
    out = []
    for kind, x, lim in (("torque", tau, tau_lim), ("speed", dq, v_lim)):
        frac = np.abs(x) / lim
        for j in range(x.shape[1]):
            hit = np.flatnonzero(frac[:, j] >= ACTIVE)
            if hit.size:
                out.append((j + 1, kind, float(t[hit[0]]), float(frac[:, j].max())))
    return sorted(out, key=lambda r: r[2])


__all__ = ["ACTIVE", "LIMIT_TOLERANCE", "TimedMotion", "active_limits", "inverse_dynamics",
           "replay", "time_optimal"]
