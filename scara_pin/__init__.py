"""scara-pin: model, simulate and compare SCARA robots on Pinocchio.

Library entry points::

    import scara_pin as sp
    robot = sp.load_robot("rprr")            # the R-P-R-R variant; "rrpr" = standard
    M = sp.mass_matrix(robot, q)             # CRBA
    C = sp.coriolis_matrix(robot, q, dq)
    G = sp.gravity(robot, q)
    run = sp.simulate("rprr", "linear-1", "apd-smc", conventions="published")
"""

from .dynamics import (
    aba_derivatives,
    coriolis_matrix,
    forward_dynamics,
    gravity,
    inverse_dynamics,
    mass_matrix,
    mcg,
    nonlinear_effects,
)
from .kinematics import (
    analytic_fk,
    fk,
    from_published_frame,
    ik,
    jacobian_det,
    manipulability,
    task_jacobian,
    to_published_frame,
)
from .model import Robot, load_robot
from .params import PRESETS, RobotParams, ScaraPinError, get_preset
from .simulate import SimulationResult, simulate

__version__ = "0.1.0"

__all__ = [
    "PRESETS", "Robot", "RobotParams", "ScaraPinError", "aba_derivatives", "analytic_fk",
    "coriolis_matrix", "fk", "forward_dynamics", "from_published_frame", "get_preset",
    "gravity", "ik", "inverse_dynamics", "jacobian_det", "load_robot", "manipulability",
    "mass_matrix", "mcg", "nonlinear_effects", "simulate", "SimulationResult", "task_jacobian",
    "to_published_frame",
]
