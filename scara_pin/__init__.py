"""scara-pin: model, simulate and compare SCARA robots on Pinocchio.

Library entry points::

    import scara_pin as sp
    robot = sp.load_robot("rprr")            # the R-P-R-R variant; "rrpr" = standard
    M = sp.mass_matrix(robot, q)             # CRBA
    C = sp.coriolis_matrix(robot, q, dq)
    G = sp.gravity(robot, q)
    run = sp.simulate("rprr", "linear-1", "apd-smc", conventions="published")
"""

from importlib.metadata import PackageNotFoundError, version

from .control.controller import CONTROLLERS, THESIS_GAINS, Controller, Gains
from .core.errors import ScaraPinError
from .design.gain_rule import default_gains, design_gains
from .design.stability import StabilityMap, closed_loop_poles, stability_map
from .dynamics.friction import Friction, FrictionParams
from .dynamics.terms import (
    aba_derivatives,
    coriolis_matrix,
    forward_dynamics,
    gravity,
    inverse_dynamics,
    mass_matrix,
    mcg,
    nonlinear_effects,
)
from .model.actuators import ACTUATOR_SETS
from .model.kinematics import analytic_fk, fk, ik, jacobian_det, manipulability, task_jacobian
from .model.params import PRESETS, RobotParams, get_preset
from .model.published_frame import from_published_frame, to_published_frame
from .model.robot import Robot, load_robot
from .motion.cycle import cycle_time, standard_cycle
from .motion.timing import time_optimal
from .motion.trajectory import JointTrajectory, Trajectory, circle, joint_trajectory, linear
from .sim.result import SimulationResult
from .sim.simulate import simulate
from .sim.spec import RunInfo, RunSpec
from .study.thesis import compare
from .viz.notebook import show

__all__ = [
    "CONTROLLERS", "PRESETS", "THESIS_GAINS", "Controller", "Friction", "FrictionParams",
    "Gains", "JointTrajectory", "Robot", "RobotParams", "RunInfo", "RunSpec", "ScaraPinError",
    "SimulationResult", "Trajectory", "aba_derivatives", "analytic_fk", "circle", "compare",
    "ACTUATOR_SETS", "show", "cycle_time", "standard_cycle", "time_optimal",
    "default_gains", "design_gains", "closed_loop_poles", "stability_map", "StabilityMap",
    "coriolis_matrix", "fk", "forward_dynamics", "from_published_frame", "get_preset",
    "gravity", "ik", "inverse_dynamics", "jacobian_det", "joint_trajectory", "linear",
    "load_robot", "manipulability", "mass_matrix", "mcg", "nonlinear_effects", "simulate",
    "task_jacobian", "to_published_frame",
]

try:
    __version__ = version("scara-pin")
except PackageNotFoundError:  # pragma: no cover - a source tree without installation
    __version__ = "0.0.0+unknown"
