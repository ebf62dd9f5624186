"""Time-optimal timing of a joint path under the actuators' torque and speed limits, by
TOPP-RA (``toppra``), with the torque from Pinocchio's RNEA (the armature included)
plus the plant's full friction, and verified by replaying the timing through inverse
dynamics.

The path q(s), s in [0, 1], is a cubic spline through the waypoints (toppra's
``SplineInterpolator``). The constraints, per joint j and path position s:

    ``|dq_j| <= v_j``,    ``|rnea(q, dq, ddq)_j + f_j(dq_j)| <= T_j(|dq_j|)``

with the plant's friction f (:class:`~scara_pin.dynamics.friction.Friction`: Coulomb,
Stribeck and viscous) and the actuator's torque-speed curve T_j
(:meth:`~scara_pin.model.actuators.Actuator.torque_available`: the peak up to the motor's
rated speed, then falling; a constant limit when ``torque_limit`` is given). Both depend
on the speed the solution runs at, which TOPP-RA's second-order form (A sdd + B sd^2 + C)
cannot hold, so the timing is a fixed point: pass k solves TOPP-RA with f and T taken at
pass k-1's speed profile sd_{k-1}(s) (pass 1 at rest: the static friction, the peak
torque), each as a term of the path alone (toppra's ``custom_term``, one one-sided
constraint for each bound), until the duration changes by less than
:data:`CONVERGENCE` (0.1 %). The replay then holds every joint within
:data:`LIMIT_TOLERANCE` of its limit at the speed it runs. No optimiser of our own: toppra
solves each parametrisation, and :func:`replay` checks the last with the full friction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import toppra
import toppra.algorithm as algo
import toppra.constraint as constraint
from toppra.constraint import DiscretizationType
from toppra.constraint.linear_constraint import LinearConstraint, canlinear_colloc_to_interpolate

from ..core.errors import ScaraPinError
from ..core.validation import as_float_array
from ..dynamics.friction import Friction, or_dissipative
from ..model.actuators import joint_limits
from .trajectory import TimedJointTrajectory

#: A replayed torque or speed may exceed its limit by this fraction (the solver's grid).
LIMIT_TOLERANCE = 0.005
#: A limit counts as active where it is used to at least this fraction.
ACTIVE = 0.98
#: Path grid points of the solver, and the largest grid accepted (its arrays are
#: (gridpoints, n) each, and each pass makes 3 RNEA calls a point).
GRIDPOINTS = 1000
MAX_GRIDPOINTS = 20_000
#: The fixed point over the speed profile stops when the duration changes by less than
#: this fraction and the path speed it found is within this fraction (of its peak) of the
#: one it assumed; after :data:`MAX_PASSES` passes it is an error.
CONVERGENCE = 1e-3
MAX_PASSES = 30


@dataclass(frozen=True)
class TimedMotion:
    """A timed rest-to-rest motion along a path.

    t (N,) [s] at the solver's grid points; q, dq, ddq (N, n) [rad, m; /s; /s^2] there
    (dq = q'(s) sd, ddq = q'(s) sdd + q''(s) sd^2); tau (N, n) the replayed joint torque
    [N m, N] (inverse dynamics with armature, plus the plant's full friction)
    duration [s]; torque_limit, speed_limit (n,) the peak limits it was timed under
    limited_by : the active limits, (joint 1-based, "torque" or "speed", time [s], used)
    torque_bound (N, n) : the torque limit at each sample's speed (the torque-speed curve;
    torque_limit where there is none) [N m, N]
    passes : TOPP-RA passes of the fixed point over the speed profile
    sd (N,) : the path speed ds/dt at the grid points [1/s] (a warm start of another
    timing of the same path: ``time_optimal(..., speed_guess=motion.sd)``)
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
    torque_bound: np.ndarray
    passes: int = 1
    sd: np.ndarray | None = None

    @property
    def peak_torque_fraction(self) -> np.ndarray:
        """``max_t |tau_j(t)| / T_j(|dq_j(t)|)`` per joint: the largest use of the torque
        available at the speed the joint runs."""
        return (np.abs(self.tau) / self.torque_bound).max(axis=0)

    @property
    def peak_speed_fraction(self) -> np.ndarray:
        return np.abs(self.dq).max(axis=0) / self.speed_limit

    def time_at_limits(self, used: float = ACTIVE) -> np.ndarray:
        """(n, 2): per joint the time [s] spent at its torque limit (column 0: |tau| at
        least ``used`` of the torque available at its speed) and at its speed limit
        (column 1), over the solver's intervals (each counted by its start): what a
        cycle's time is made of."""
        dt = np.diff(self.t)[:, None]
        torque = (np.abs(self.tau) / self.torque_bound)[:-1] >= used
        speed = (np.abs(self.dq) / self.speed_limit)[:-1] >= used
        return np.column_stack([(dt * torque).sum(axis=0), (dt * speed).sum(axis=0)])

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


#: The path speed at which a stop on the path (sd = 0, the ends) is read for the
#: friction's direction [1/s]: static friction there opposes the motion it starts or ends.
AT_REST_SD = 1e-9


def rest_direction(q1: np.ndarray) -> np.ndarray:
    """The direction of motion at each grid point (N, n), for the friction's sign where
    the path speed is 0: the tangent q'(s), except at the two ends, where it is the
    neighbouring point's (the motion that starts or ends there; q'(0) of a joint that
    barely moves may point the other way)."""
    d = np.array(q1, dtype=float, copy=True)
    if len(d) > 2:
        d[0], d[-1] = d[1], d[-2]
    return d


def replay(robot, friction: Friction, q, dq, ddq, *, direction=None) -> np.ndarray:
    """The joint torques the timed motion takes: RNEA + the plant's friction torque
    (:meth:`Friction.torque`, its full model), sample by sample. ``direction`` (N, n)
    (:func:`rest_direction`): where a sample is at rest (dq = 0, the ends of a
    rest-to-rest motion) its friction is the static friction against the motion it
    starts or ends, ``friction.torque(direction AT_REST_SD)``, not sign(0) = 0."""
    inv = inverse_dynamics(robot)
    dq = np.asarray(dq, dtype=float)
    v = dq.copy()
    if direction is not None:
        rest = ~np.any(dq, axis=1)
        v[rest] = np.asarray(direction, dtype=float)[rest] * AT_REST_SD
    return np.array([inv(a, b, c) for a, b, c in zip(q, dq, ddq, strict=True)]) \
        + friction.torque(v)


def check_gridpoints(gridpoints) -> int:
    """``gridpoints`` if it is a whole number from 2 to :data:`MAX_GRIDPOINTS` (the TOPP-RA
    grid over a path); one line otherwise."""
    if isinstance(gridpoints, bool) or not isinstance(gridpoints, (int, np.integer)) or \
            not 2 <= gridpoints <= MAX_GRIDPOINTS:
        raise ScaraPinError(f"gridpoints must be a whole number from 2 to {MAX_GRIDPOINTS:,} "
                            f"(the TOPP-RA grid over the path), got {gridpoints!r}")
    return int(gridpoints)


def time_optimal(robot, waypoints, *, friction: Friction | None = None,
                 torque_limit=None, speed_limit=None,
                 gridpoints: int = GRIDPOINTS, speed_guess=None) -> TimedMotion:
    """The fastest rest-to-rest timing of the joint path through ``waypoints`` (N, n)
    under the actuators' limits (``robot.actuators``: their torque-speed curves and speed
    limits, or a constant ``torque_limit`` and ``speed_limit`` per joint) and the plant's
    full friction, verified by replaying it (see the module docstring).

    robot : Robot (its ``actuators`` give the limits unless given here)
    waypoints : (N, n) the joint path [rad, m], splined through
    friction : the plant's friction (default: the study's, dissipative)
    torque_limit, speed_limit : per joint [N m, N; rad/s, m/s], instead of the actuators'
    (a torque_limit given here is constant: no torque-speed curve)
    gridpoints : the solver's grid over the path (2 to :data:`MAX_GRIDPOINTS`)
    speed_guess : (gridpoints,) path speeds [1/s] where the fixed point starts, e.g. the
    ``sd`` of a timing of the same path with another payload (default: at rest); the
    result is the same to the fixed point's tolerance, in fewer passes

    Raises ScaraPinError when no timing exists (a limit below what the path needs at
    rest, e.g. a payload no actuator can hold), naming the joint.
    """
    check_gridpoints(gridpoints)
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
    curve = robot.actuators if robot.actuators and torque_limit is None else None
    tau_lim = tau_lim if torque_limit is None else np.broadcast_to(
        np.asarray(torque_limit, float), (robot.nv,)).copy()
    v_lim = v_lim if speed_limit is None else np.broadcast_to(
        np.asarray(speed_limit, float), (robot.nv,)).copy()
    if tau_lim is None or v_lim is None:
        raise ScaraPinError(f"{robot.name} has no actuators: load it with actuators=NAME "
                            "(sp.ACTUATOR_SETS) or give torque_limit and speed_limit")

    def available(speed: np.ndarray) -> np.ndarray:
        """T_j(|dq_j|), (N, n): the torque-speed curve, or the constant limit (a speed
        beyond its limit, by the solver's round-off, reads the curve at the limit: the
        speed check holds it)."""
        if curve is None:
            return np.broadcast_to(tau_lim, speed.shape)
        return np.column_stack([a.torque_available(np.minimum(speed[:, j], v_lim[j]))
                                for j, a in enumerate(curve)])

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
    grid = np.linspace(0, 1, gridpoints)
    q, q1, q2 = path(grid), path(grid, 1), path(grid, 2)
    pc_vel = constraint.JointVelocityConstraint(np.c_[-v_lim, v_lim])
    dynamics = _path_dynamics(robot, q, q1, q2)
    feed = feasible = np.zeros(gridpoints)  # the speed profile a pass assumes; pass 1 at rest
    if speed_guess is not None:
        feed = as_float_array(speed_guess, "speed_guess")
        if feed.shape != (gridpoints,) or not np.all(np.isfinite(feed)) or np.any(feed < 0):
            raise ScaraPinError(f"speed_guess must be {gridpoints} finite path speeds >= 0 "
                                "[1/s] (a TimedMotion's sd on the same grid)")
    duration = previous = None
    passes = 0
    while True:
        passes += 1
        if passes > MAX_PASSES:
            raise ScaraPinError(f"the timing's speed profile did not settle in {MAX_PASSES} "
                                f"passes (the last two durations {previous:.6g} and "
                                f"{duration:.6g} s): the friction or the torque-speed curve "
                                "changes too fast with speed on this path")
        solved = _solve(path, grid, q1, feed, pc_vel, dynamics, friction, tau_lim,
                        available)
        if solved is None:
            if not feed.any() or feed is feasible:
                raise ScaraPinError("TOPP-RA finds no timing within the limits: a joint's "
                                    "torque limit is below what the path needs at some point")
            # the assumed speeds leave too little torque (the curve falls with speed): go
            # half way back to the last profile that had a timing
            feed = 0.5 * (feed + feasible)
            continue
        sd, sdd = solved
        t = _times(grid, sd)
        previous, duration = duration, float(t[-1])
        if previous is not None and abs(duration - previous) <= CONVERGENCE * duration \
                and np.max(np.abs(sd - feed)) <= CONVERGENCE * np.max(sd):
            break  # the speeds it ran at are the speeds it assumed
        feasible, feed = feed, sd
    dq = q1 * sd[:, None]
    ddq = q1 * sdd[:, None] + q2 * (sd**2)[:, None]
    tau = replay(robot, friction, q, dq, ddq, direction=rest_direction(q1))
    bound = np.array(available(np.abs(dq)), dtype=float)
    motion = TimedMotion(t, q, dq, ddq, tau, duration, tau_lim, v_lim,
                         active_limits(t, tau, dq, bound, v_lim), bound, passes, sd)
    over = np.maximum(motion.peak_torque_fraction, motion.peak_speed_fraction)
    if np.any(over > 1 + LIMIT_TOLERANCE):
        j = int(np.argmax(over))
        raise ScaraPinError(f"the timed motion exceeds joint {j + 1}'s limit by "
                            f"{100 * (over[j] - 1):.1f} % on replay (tolerance "
                            f"{100 * LIMIT_TOLERANCE:g} %)")
    return motion


class _TorqueBound(LinearConstraint):
    """toppra's second-order torque constraint with its coefficients given on the grid:
    a(s) sdd + b(s) sd^2 + c(s) = w, F w <= g (a, b, c: (N, n), from the path's inverse
    dynamics once per path, c with the pass's path term), collocated at the grid points
    and interpolated between them as toppra's ``SecondOrderConstraint`` does."""

    def __init__(self, a, b, c, F, g) -> None:
        super().__init__()
        self.set_discretization_type(DiscretizationType.Interpolation)
        self._coefficients = a, b, c, F, g

    def compute_constraint_params(self, path, gridpoints):
        a, b, c, F, g = self._coefficients
        N = len(gridpoints)
        return canlinear_colloc_to_interpolate(
            a, b, c, np.broadcast_to(F, (N, *F.shape)), np.broadcast_to(g, (N, len(g))),
            None, None, gridpoints)


def _path_dynamics(robot, q, q1, q2):
    """(a, b, c) (N, n) of rnea(q, q' sd, q' sdd + q'' sd^2) = a sdd + b sd^2 + c along the
    path: a = rnea(q, 0, q') - c, b = rnea(q, q', q'') - c, c = rnea(q, 0, 0)."""
    inv, zero = inverse_dynamics(robot), np.zeros(robot.nv)
    c = np.array([inv(x, zero, zero) for x in q])
    a = np.array([inv(x, zero, d1) for x, d1 in zip(q, q1, strict=True)]) - c
    b = np.array([inv(x, d1, d2) for x, d1, d2 in zip(q, q1, q2, strict=True)]) - c
    return a, b, c


def _solve(path, grid, q1, feed, pc_vel, dynamics, friction, tau_lim, available):
    """One TOPP-RA pass with the friction and the torque-speed curve taken at the path
    speed ``feed`` (gridpoints,): (sd, sdd) on the grid, or None where no timing exists.
    Each bound is one one-sided constraint whose path term is the friction plus (upper)
    or minus (lower) the torque the curve loses at that speed."""
    n = q1.shape[1]
    # at rest (pass 1, the ends) a little above it, so that the Coulomb and Stribeck
    # forces oppose the motion that starts or ends there (:func:`rest_direction`)
    dq = np.where(feed[:, None] > 0, q1 * feed[:, None], rest_direction(q1) * AT_REST_SD)
    fric, reserve = friction.torque(dq), tau_lim - available(np.abs(dq))
    a, b, c = dynamics
    eye = np.eye(n)
    upper = _TorqueBound(a, b, c + fric + reserve, eye, tau_lim)
    lower = _TorqueBound(a, b, c + fric - reserve, -eye, tau_lim)
    instance = algo.TOPPRA([pc_vel, upper, lower], path, gridpoints=grid,
                           parametrizer="ParametrizeConstAccel")
    if instance.compute_trajectory(0.0, 0.0) is None:
        return None
    # the solver's own solution on its grid: x = sd^2 and u = sdd, x_{i+1} = x_i + 2 u_i ds
    data = instance.problem_data
    return np.maximum(data.sd_vec, 0.0), np.r_[data.sdd_vec, data.sdd_vec[-1]]


def _times(grid: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """t at the grid points of a path speed sd(s) with constant sdd between them:
    dt_i = 2 ds_i / (sd_i + sd_{i+1}) [s]."""
    ds = np.diff(grid)
    with np.errstate(divide="ignore"):
        dt = np.where(sd[:-1] + sd[1:] > 0, 2 * ds / (sd[:-1] + sd[1:]), 0.0)
    return np.r_[0.0, np.cumsum(dt)]


def active_limits(t, tau, dq, tau_lim, v_lim) -> list:
    """Where a limit is used to at least :data:`ACTIVE` of it: (joint, kind, first time,
    largest fraction), ordered by first time. ``tau_lim`` (n,) or (N, n): the torque
    limit at each sample (the torque-speed curve at its speed)."""
    out = []
    for kind, x, lim in (("torque", tau, tau_lim), ("speed", dq, v_lim)):
        frac = np.abs(x) / lim
        for j in range(x.shape[1]):
            hit = np.flatnonzero(frac[:, j] >= ACTIVE)
            if hit.size:
                out.append((j + 1, kind, float(t[hit[0]]), float(frac[:, j].max())))
    return sorted(out, key=lambda r: r[2])


__all__ = ["ACTIVE", "CONVERGENCE", "LIMIT_TOLERANCE", "MAX_GRIDPOINTS", "MAX_PASSES",
           "TimedMotion", "active_limits", "inverse_dynamics",
           "replay", "rest_direction", "time_optimal", "AT_REST_SD"]
