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

from .model import Robot
from .params import get_preset
from .thesis import MODELS, ladder, link_arrays, standard_mcg, variant_mcg
from .validation import choice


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
        return self.data.ddq.copy(), ddq_dq.copy(), ddq_dv.copy(), minv.copy()

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        return pin.rnea(self.model, self.data, q, dq, ddq)


class ClosedFormPlant:
    """The published closed-form model as the plant (``scara_pin.thesis``).

    ddq = M^-1 (tau - C(q, dq) dq - G) with the published M, C, G of ``model``
    ("rprr-code" reproduces the appendix code; "rprr-text" and "rrpr-text" the
    printed equations). Derivatives: d ddq/d dq is exact (C is linear in dq:
    d(C dq)/d dq_j = C(q, e_j) dq + C(q, dq) e_j); d ddq/dq by central differences
    (the closed forms are smooth trigonometric polynomials), all in one batched call.
    """

    def __init__(self, model: str = "rprr-code", params=None, *, form=None,
                 h: float = 1e-6) -> None:
        choice(model, MODELS, "published model")
        self.name = f"closed-form {model}"
        params = params or get_preset("thesis")
        topology = model.split("-")[0]
        self._links = link_arrays(params, topology)
        #: the published form by default; any rung of ``thesis.ladder`` may be given
        self._form = form if form is not None else ladder(model, params.gravity)[0].form
        self._fn = variant_mcg if topology == "rprr" else standard_mcg
        self.h = h

    def _mcg(self, q, dq):
        return self._fn(q, dq, self._links, self._form)

    def aba(self, q, dq, tau) -> np.ndarray:
        M, C, G = self._mcg(q[None], dq[None])
        return np.linalg.solve(M[0], tau - C[0] @ dq - G[0])

    def aba_derivatives(self, q, dq, tau):
        n, h = len(q), self.h
        eye = np.eye(n)
        qs = np.empty((3 * n + 1, n))  # q; q +- h e_j; q (for C(q, e_j))
        qs[:] = q
        qs[1:n + 1] += h * eye
        qs[n + 1:2 * n + 1] -= h * eye
        dqs = np.empty((3 * n + 1, n))
        dqs[:2 * n + 1] = dq
        dqs[2 * n + 1:] = eye
        M, C, G = self._mcg(qs, dqs)
        rhs = tau - np.einsum("kij,kj->ki", C[: 2 * n + 1], dqs[: 2 * n + 1]) - G[: 2 * n + 1]
        ddq_all = np.linalg.solve(M[: 2 * n + 1], rhs[..., None])[..., 0]
        ddq = ddq_all[0]
        ddq_dq = ((ddq_all[1:n + 1] - ddq_all[n + 1:2 * n + 1]) / (2 * h)).T
        minv = np.linalg.inv(M[0])
        dh_ddq = np.einsum("jik,k->ij", C[2 * n + 1:], dq) + C[0]  # d(C dq)/d dq, column j
        return ddq, ddq_dq, -minv @ dh_ddq, minv

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        M, C, G = self._mcg(q[None], dq[None])
        return M[0] @ ddq + C[0] @ dq + G[0]
