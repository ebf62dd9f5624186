"""Computed torque: u = M(q) (ddq_ref + Kp e + Kd de) + C(q, dq) dq + G(q)
= rnea(q, dq, ddq_ref + Kp e + Kd de) of the nominal model at the measured state.

Kp [1/s^2] and Kd [1/s] are acceleration gains: the PD acts through M, and each joint's
error obeys e'' + Kd e' + Kp e = 0 when the model is exact."""

from __future__ import annotations

from .law import ControllerLaw
from .pd import pd_law

CONTROLLER = ControllerLaw(
    name="computed-torque", label="computed torque", colour="tab:orange",
    equation="rnea(q, dq, ddq_ref + Kp e + Kd de) (acceleration gains)",
    law=pd_law, model="inverse-dynamics",
    acceleration_gains=True)
