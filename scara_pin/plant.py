"""Plants: the rigid-body model the closed loop integrates, behind one interface.

A plant gives ``aba(q, dq, tau) -> ddq``, ``aba_derivatives(q, dq, tau) ->
(ddq, d ddq/dq, d ddq/d dq, M^-1)`` and ``inverse_dynamics(q, dq, ddq) -> tau``, each
for one state (n,). :class:`PinocchioPlant` is the default; the published
closed-form model (``scara_pin.thesis``) is a plant too, so the effect of the
equation errors on tracking can be measured with everything else equal.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .dynamics import symmetrize_upper
from .model import Robot


class PinocchioPlant:
    """Forward and inverse dynamics of a loaded robot by Pinocchio (ABA, RNEA)."""

    name = "pinocchio"

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()

    def aba(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return pin.aba(self.model, self.data, q, dq, tau)

    def aba_derivatives(self, q, dq, tau):
        """(ddq, d ddq/dq, d ddq/d dq, M^-1); ABA's derivatives compute ddq on the way."""
        ddq_dq, ddq_dv, minv = pin.computeABADerivatives(self.model, self.data, q, dq, tau)
        return self.data.ddq.copy(), ddq_dq, ddq_dv, symmetrize_upper(minv)

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        return pin.rnea(self.model, self.data, q, dq, ddq)
