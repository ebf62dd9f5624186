"""Computed torque: u = M(q) (ddq_ref + Kp e + Kd de) + C(q, dq) dq + G(q)
= rnea(q, dq, ddq_ref + Kp e + Kd de) of the nominal model at the measured state.

Kp [1/s^2] and Kd [1/s] are acceleration gains: the PD acts through M, and each joint's
error obeys e'' + Kd e' + Kp e = 0 when the model is exact."""

from __future__ import annotations

from ..gains import Gains
from .law import ControllerLaw
from .pd import pd_law


def default_gains(robot, bandwidth_hz: float = 5.0, damping: float = 1.0) -> Gains:
    """:meth:`Gains.for_computed_torque`: Kp = w^2, Kd = 2 zeta w at ``bandwidth_hz``."""
    return Gains.for_computed_torque(robot.nv, bandwidth_hz=bandwidth_hz, damping=damping)


CONTROLLER = ControllerLaw(
    name="computed-torque", label="computed torque", colour="tab:orange",
    equation="rnea(q, dq, ddq_ref + Kp e + Kd de) (acceleration gains)",
    law=pd_law, default_gains=default_gains, model="inverse-dynamics",
    acceleration_gains=True)
