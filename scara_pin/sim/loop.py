"""The closed loop in numpy: its right-hand side, Jacobian and outputs, and the
reference table.

The engine (:mod:`scara_pin.sim.engine`) steps the same loop with compiled kernels;
this numpy form serves the variable-step scipy reference, RK4's stability check
and the outputs at the stored samples.

State y = [q (n), dq (n), tau_hat (n; 0 without adaptation)], and

    dy/dt = [dq;  aba(q, dq, u - f(dq));  sigma s]

with u the controller torque and f the friction torque (``M ddq = u - f - C dq - G``).
The closed-loop Jacobian used by the implicit scheme is assembled from
Pinocchio's ABA derivatives (A = d ddq/dq, B = d ddq/d dq, M^-1) and the
controller's and friction's own partials:

    d ddq/dq = A - M^-1 diag(du/de),   d ddq/d dq = B - M^-1 diag(du/d de + df/d dq),
    d ddq/d tau_hat = M^-1,   d(sigma s)/dq = -sigma lambda,  d(sigma s)/d dq = -sigma.

Also here: the reference table the fixed-step engine reads.
"""

from __future__ import annotations

import math

import numpy as np

from ..controllers import Controller
from ..friction import Friction
from ..trajectory import JointReference


class ReferenceTable:
    """The reference precomputed at every time the fixed-step scheme asks for.

    ``side = -1`` returns the left limit: a step's last stage must see the
    reference of the interval it closes, so that a held (piecewise constant)
    reference whose jumps fall on step boundaries is integrated exactly.
    """

    def __init__(self, reference: JointReference, h_table: float, t_end: float) -> None:
        n = int(math.ceil(t_end / h_table - 1e-9)) + 2
        self.h = h_table
        self.t = np.arange(n) * h_table
        self.reference = reference
        self.right = self._signals(self.t)
        if reference.mode == "published":
            self.left = self._signals(self.t - 1e-7 * h_table)
        else:
            self.left = self.right

    def _signals(self, t: np.ndarray):
        """(qd, dqd, d qd/dt, d dqd/dt). A held reference is constant between its
        jumps, so its time rates are zero (its dqd is a sampled signal, not d qd/dt)."""
        qd, dqd, ddqd = self.reference.evaluate(t)
        if self.reference.mode == "published":
            return qd, dqd, np.zeros_like(qd), np.zeros_like(qd)
        return qd, dqd, dqd, ddqd

    def many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(qd, dqd) at times t (N,), from the table when t lies on its grid."""
        i = np.rint(t / self.h).astype(int)
        if len(t) and i.max() < len(self.t) and np.allclose(self.t[i], t, rtol=0,
                                                            atol=1e-9 * self.h):
            return self.right[0][i], self.right[1][i]
        qd, dqd, _ = self.reference.evaluate(t)
        return qd, dqd

    def __call__(self, t: float, side: int = 1):
        """(qd, dqd, d qd/dt, d dqd/dt) at t, each (n,)."""
        i = int(t / self.h + 0.5)
        if i < len(self.t) and abs(self.t[i] - t) <= 1e-9 * self.h:
            table = self.right if side > 0 else self.left
            return table[0][i], table[1][i], table[2][i], table[3][i]
        eps = 0.0 if side > 0 else 1e-7 * self.h
        return tuple(x[0] for x in self._signals(np.array([t - eps])))


class ClosedLoop:
    """The right-hand side and Jacobian of the closed loop (see module docstring)."""

    def __init__(self, plant, controller: Controller, friction: Friction, reference,
                 n: int) -> None:
        self.plant = plant
        self.controller = controller
        self.friction = friction
        self.reference = reference  # (t, side) -> (qd, dqd, d qd/dt, d dqd/dt), e.g. a table
        self.n = n
        self.adaptive = controller.adaptive
        self.ny = 3 * n  # tau_hat stays 0 without adaptation
        #: measurement noise added to q and dq as the controller sees them (held per
        #: step); None when there is none (the common case skips the two subtractions)
        self.noise_q: np.ndarray | None = None
        self.noise_dq: np.ndarray | None = None
        #: a held reference has zero time rates between its jumps: df/dt = 0
        self._held = getattr(getattr(reference, "reference", None), "mode", "") == "published"

    def _split(self, y):
        n = self.n
        return y[:n], y[n:2 * n], (y[2 * n:3 * n] if self.adaptive else None)

    def _model(self, q, dq, e, de, ddq_ref, partials=False):
        """The model term of a model-based controller at the measured state (or None)."""
        ctrl = self.controller
        if not ctrl.model_based:
            return None
        nq = 0.0 if self.noise_q is None else self.noise_q
        ndq = 0.0 if self.noise_dq is None else self.noise_dq
        args = ctrl.model_input(q + nq, dq + ndq, e, de, ddq_ref)
        return ctrl.model_partials(*args) if partials else ctrl.model_term(*args)

    def rhs(self, t: float, y: np.ndarray, side: int = 1) -> np.ndarray:
        """dy/dt at (t, y); ``side = -1`` takes the reference's left limit at t."""
        q, dq, tau_hat = self._split(y)
        qd, dqd, _, ddqd = self.reference(t, side)
        e, de = qd - q, dqd - dq
        if self.noise_q is not None:
            e, de = e - self.noise_q, de - self.noise_dq
        u = self.controller.torque(e, de, tau_hat, self._model(q, dq, e, de, ddqd))
        ddq = self.plant.aba(q, dq, u - self.friction.torque(dq))
        if self.adaptive:
            return np.concatenate((dq, ddq, self.controller.adaptation(e, de)))
        return np.concatenate((dq, ddq, np.zeros(self.n)))

    def _linearise(self, t: float, y: np.ndarray):
        """f(t, y), the blocks of the closed-loop Jacobian and df/dt at (t, y).

        The reference drives the loop: with its time rates r_q = d qd/dt and
        r_v = d dqd/dt, df/dt = [0; M^-1 (du/de r_q + du/d de r_v); sigma (lambda r_q + r_v)]
        (zero for a held reference between its jumps).
        """
        q, dq, tau_hat = self._split(y)
        qd, dqd, rate_q, rate_v = self.reference(t)
        e, de = qd - q, dqd - dq
        if self.noise_q is not None:
            e, de = e - self.noise_q, de - self.noise_dq
        ctrl = self.controller
        model = self._model(q, dq, e, de, rate_v, partials=True)
        u, du_de, du_dde, du_dth = ctrl.torque_and_partials(
            e, de, tau_hat, None if model is None else model[0])
        f, df = self.friction.torque_and_derivative(dq)
        ddq, A, B, minv = self.plant.aba_derivatives(q, dq, u - f)
        Aq = A - minv * du_de                  # d ddq / dq
        Av = B - minv * (du_dde + df)          # d ddq / d dq
        if model is not None:  # the model term's full partials, M^-1 diag(free) P
            _, Pq, Pv, M = model
            if ctrl.kind == "computed-torque":
                Pq, Pv = Pq - M * ctrl.gains.kp, Pv - M * ctrl.gains.kd
            free = np.ones(self.n) if ctrl.torque_limit is None else \
                (np.abs(u) < ctrl.torque_limit).astype(float)
            Aq = Aq + minv @ (free[:, None] * Pq)
            Av = Av + minv @ (free[:, None] * Pv)
        if self.adaptive:  # d ddq / d tau_hat (M^-1 itself unless u is clipped)
            Ath = minv if ctrl.torque_limit is None else minv * du_dth
            ds = ctrl.adaptation(e, de)
        else:
            Ath = ds = None
        if self._held:
            return dq, ddq, ds, Aq, Av, Ath, None, None
        ft_v = minv @ (du_de * rate_q + du_dde * rate_v)
        if model is not None and ctrl.kind == "computed-torque":
            g = ctrl.gains
            free = np.ones(self.n) if ctrl.torque_limit is None else \
                (np.abs(u) < ctrl.torque_limit).astype(float)
            ft_v = ft_v + minv @ (free * (model[3] @ (g.kp * rate_q + g.kd * rate_v)))
        ft_t = ctrl.adaptation(rate_q, rate_v) if self.adaptive else None
        return dq, ddq, ds, Aq, Av, Ath, ft_v, ft_t

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        """The dense closed-loop Jacobian d f / d y (ny, ny)."""
        n = self.n
        _, _, _, Aq, Av, Ath, _, _ = self._linearise(t, y)
        J = np.zeros((self.ny, self.ny))
        J[:n, n:2 * n] = np.eye(n)
        J[n:2 * n, :n] = Aq
        J[n:2 * n, n:2 * n] = Av
        if self.adaptive:
            g = self.controller.gains
            J[n:2 * n, 2 * n:] = Ath
            J[2 * n:, :n] = np.diag(-g.sigma * g.lam)
            J[2 * n:, n:2 * n] = -g.sigma * np.eye(n)
        return J

    def outputs(self, t: np.ndarray, Y: np.ndarray, reference: JointReference, *,
                noise_q=0.0, noise_dq=0.0):
        """Reference, control torque and friction torque at stored samples (time-first).
        ``noise_q``/``noise_dq`` (N, n): the measurement noise the controller saw."""
        n = self.n
        table = self.reference
        qd, dqd = table.many(t) if hasattr(table, "many") else reference.evaluate(t)[:2]
        q, dq = Y[:, :n], Y[:, n:2 * n]
        tau_hat = Y[:, 2 * n:3 * n] if self.adaptive else np.zeros_like(q)
        ctrl = self.controller
        e, de = qd - q - noise_q, dqd - dq - noise_dq
        model = None
        if ctrl.model_based:
            ddqd = reference.evaluate(t)[2] if reference.mode != "published" else \
                np.zeros_like(q)
            model = ctrl.model_term(*ctrl.model_input(q + noise_q, dq + noise_dq, e, de, ddqd))
        u = ctrl.torque(e, de, tau_hat if self.adaptive else None, model)
        return qd, dqd, u, tau_hat, self.friction.torque(dq)
