"""The standard SCARA cycle and its minimum time with real actuators.

The cycle (the figure SCARA makers quote): 25 mm up, 305 mm across, 25 mm down, and back
along the same path, with the tool's yaw held. Both robots get it at the same place in
the URDF frame: the 305 mm segment runs along y, centred on the x axis at x = the
placement's radius (:data:`PLACEMENTS`), at height :data:`Z_LOW` + 25 mm; its corners are
blended with quarter circles of radius :data:`BLEND_RADIUS`. The motion goes there at
rest-to-rest time-optimal timing (:func:`~scara_pin.motion.timing.time_optimal`), stops, and
comes back the same way: the cycle time is the sum of the two.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.errors import ScaraPinError
from ..core.validation import choice, positive
from ..dynamics.friction import Friction
from ..model.actuators import DEFAULT_SET
from ..model.kinematics import ik
from ..model.robot import Robot, as_robot, load_robot
from .timing import GRIDPOINTS, TimedMotion, time_optimal

#: The cycle's dimensions [m]: up, across, down.
RISE, ACROSS = 0.025, 0.305
#: Corner blend radius [m].
BLEND_RADIUS = 0.010
#: Height of the cycle's low points [m] (the slider 50 mm above its zero at d0 = 0.25 m).
Z_LOW = 0.30
#: Where the segment's midpoint sits: its distance from the base axis [m]. Inner: at
#: r = L1; outer: its ends at 0.43 m of the 0.5 m reach.
PLACEMENTS = {"inner": 0.25, "mid": 0.33, "outer": 0.40}
#: Points per metre of path the joint path is built from (IK at each).
POINTS_PER_M = 1000


@dataclass(frozen=True)
class CatalogueCycle:
    """A maker's standard-cycle figure, to hold a modelled cycle time against.

    name, reach_m [m], payload_kg [kg], cycle_time_s [s]; speeds : the joint speed limits
    it quotes (as printed); source : where the figures come from
    """

    name: str
    reach_m: float
    payload_kg: float
    cycle_time_s: float
    speeds: tuple[tuple[str, str], ...]
    source: str


#: A catalogue SCARA of like reach and payload: its speed limits are the default set's
#: (J1 450 deg/s = 7.85 rad/s, J2 720 deg/s = 12.6 rad/s, Z 2.05 m/s, T 2400 deg/s).
CATALOGUE = CatalogueCycle(
    "Denso HS-4555G class", 0.55, 2.0, 0.35,
    (("J1", "450 deg/s"), ("J2", "720 deg/s"), ("Z", "2050 mm/s"), ("T", "2400 deg/s")),
    "the maker's catalogue class of a 550 mm-reach SCARA: standard cycle (25 mm up, "
    "300 mm across, 25 mm down and back) 0.35 s with 2 kg")


def speed_bound(motion: TimedMotion) -> float:
    """The least time of a timed leg under its speed limits alone [s]: each joint's travel
    (the sum of |dq| dt) over its top speed, the largest over the joints; what instant
    acceleration would leave."""
    travel = np.abs(np.diff(motion.q, axis=0)).sum(axis=0)
    return float((travel / motion.speed_limit).max())


@dataclass(frozen=True)
class CycleResult:
    """The standard cycle's minimum time on one robot.

    robot, actuators, placement, payload_kg : what was timed
    go, back : the two timed motions; cycle_time_s = go + back [s]
    """

    robot: str
    actuators: str
    placement: str
    payload_kg: float
    go: TimedMotion
    back: TimedMotion

    @property
    def cycle_time_s(self) -> float:
        return self.go.duration + self.back.duration

    @property
    def limited_by(self) -> list[dict]:
        """The active limits: joint, limit (torque or speed), time [s] in the cycle."""
        out = [{"joint": j, "limit": k, "time_s": t, "used": f, "leg": "go"}
               for j, k, t, f in self.go.limited_by]
        out += [{"joint": j, "limit": k, "time_s": self.go.duration + t, "used": f,
                 "leg": "back"} for j, k, t, f in self.back.limited_by]
        return out

    def peak_torques(self) -> dict:
        """Per joint: the peak ``|tau|`` over the cycle and its limit [N m, N]."""
        peak = np.maximum(np.abs(self.go.tau).max(axis=0), np.abs(self.back.tau).max(axis=0))
        return {"peak": peak.tolist(), "limit": self.go.torque_limit.tolist()}

    def energy(self) -> float:
        """The actuators' ``|work|`` over the cycle [J]."""
        return self.go.energy() + self.back.energy()

    def as_dict(self) -> dict:
        return {"robot": self.robot, "actuators": self.actuators, "placement": self.placement,
                "payload_kg": self.payload_kg, "cycle_time_s": self.cycle_time_s,
                "go_s": self.go.duration, "back_s": self.back.duration,
                "limited_by": self.limited_by, "peak_torques": self.peak_torques(),
                "energy_j": self.energy(),
                "units": {"cycle_time_s": "s", "peak_torques": "N m or N (slider)",
                          "energy_j": "J"}}


def cycle_points(placement: str = "mid") -> np.ndarray:
    """The cycle's path there, (N, 3) points [m] in the URDF frame (see the module)."""
    choice(placement, PLACEMENTS, "placement")
    x, r = PLACEMENTS[placement], BLEND_RADIUS
    y0, y1 = -ACROSS / 2, ACROSS / 2
    z0, z1 = Z_LOW, Z_LOW + RISE

    def line(a, b):
        n = max(2, int(np.ceil(np.linalg.norm(np.subtract(b, a)) * POINTS_PER_M)) + 1)
        return np.linspace(a, b, n)

    def arc(center, start_angle, end_angle):
        n = max(3, int(np.ceil(abs(end_angle - start_angle) * r * POINTS_PER_M)) + 1)
        a = np.linspace(start_angle, end_angle, n)
        return np.c_[np.full(n, x), center[0] + r * np.cos(a), center[1] + r * np.sin(a)]

    parts = [line((x, y0, z0), (x, y0, z1 - r)),
             arc((y0 + r, z1 - r), np.pi, np.pi / 2),
             line((x, y0 + r, z1), (x, y1 - r, z1)),
             arc((y1 - r, z1 - r), np.pi / 2, 0.0),
             line((x, y1, z1 - r), (x, y1, z0))]
    pts = np.vstack([p if k == 0 else p[1:] for k, p in enumerate(parts)])
    return pts


def standard_cycle(robot: Robot, *, placement: str = "mid") -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3) [m], joint path (N, n)) of the cycle there on ``robot`` (elbow
    branch +1, the tool's joint held at theta4 = 0).

    robot : Robot (rprr or rrpr)
    placement : "inner", "mid" or "outer" (:data:`PLACEMENTS`)
    """
    robot = as_robot(robot)
    pts = cycle_points(placement)
    return pts, ik(robot, pts, elbow=1)


def cycle_time(robot_name: str, *, payload: float = 2.0, actuators: str | None = None,
               placement: str = "mid", friction: Friction | None = None,
               gridpoints: int = GRIDPOINTS, start_from: CycleResult | None = None,
               params=None) -> CycleResult:
    """The minimum time of the standard cycle on one robot.

    robot_name : "rprr" or "rrpr"
    payload : the payload [kg]
    actuators : an actuator set's name (default: the first of :data:`ACTUATOR_SETS`)
    placement : "inner", "mid" or "outer" (:data:`PLACEMENTS`)
    friction : the plant's friction (default: the study's, dissipative)
    gridpoints : the TOPP-RA grid over each leg
    start_from : a cycle of the same robot and placement (another payload, friction or
    grid) whose path speeds, interpolated onto this grid, start each leg's fixed point
    (a warm start: the same result to the fixed point's tolerance, in fewer passes)
    params : the robot's RobotParams (other link lengths or masses; default the preset's),
    built into its URDF and loaded through Pinocchio as ``load_robot`` does
    """
    positive(payload, "payload [kg]", allow_zero=True)
    actuators = actuators or DEFAULT_SET
    robot = load_robot(robot_name, payload=payload, actuators=actuators, params=params)
    if not robot.is_scara:
        raise ScaraPinError("the standard cycle is for rprr and rrpr")
    _, q = standard_cycle(robot, placement=placement)
    guess = (None, None)
    if start_from is not None:
        if (start_from.robot, start_from.placement) != (robot.name, placement):
            raise ScaraPinError("start_from must be a cycle of the same robot and placement")
        s_new = np.linspace(0.0, 1.0, gridpoints)
        guess = tuple(np.interp(s_new, np.linspace(0.0, 1.0, len(leg.sd)), leg.sd)
                      for leg in (start_from.go, start_from.back))
    go = time_optimal(robot, q, friction=friction, gridpoints=gridpoints, speed_guess=guess[0])
    back = time_optimal(robot, q[::-1], friction=friction, gridpoints=gridpoints,
                        speed_guess=guess[1])
    return CycleResult(robot.name, robot.actuator_set, placement, float(payload), go, back)


__all__ = ["ACROSS", "BLEND_RADIUS", "CATALOGUE", "CatalogueCycle", "CycleResult",
           "PLACEMENTS", "RISE", "Z_LOW", "cycle_points", "cycle_time", "speed_bound",
           "standard_cycle"]
