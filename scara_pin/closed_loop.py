"""The closed loop: plant + friction + controller, its Jacobian, and its steps.

State y = [q (4), dq (4), tau_hat (4, APD-SMC only)], and

    dy/dt = [dq;  aba(q, dq, u - f(dq));  sigma s]

with u the controller torque and f the friction torque (``M ddq = u - f - C dq - G``).
The closed-loop Jacobian used by the implicit scheme is assembled from
Pinocchio's ABA derivatives (A = d ddq/dq, B = d ddq/d dq, M^-1) and the
controller's and friction's own partials (DESIGN section 7):

    d ddq/dq = A - M^-1 diag(du/de),   d ddq/d dq = B - M^-1 diag(du/d de + df/d dq),
    d ddq/d tau_hat = M^-1,   d(sigma s)/dq = -sigma lambda,  d(sigma s)/d dq = -sigma.

Also here: the reference table the fixed-step schemes read, and sampled-data
control (zero-order hold).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dgetrf as _dgetrf
from scipy.linalg.lapack import dgetrs as _dgetrs

from .controllers import Controller
from .friction import Friction
from .integrators import GAMMA
from .params import ScaraPinError
from .trajectory import JointReference

_EYE4 = np.eye(4)
_ZERO4 = np.zeros(4)
#: Names of the state components, for error messages.
STATE_NAMES = [f"{k}[{j + 1}]" for k in ("q", "dq", "tau_hat") for j in range(4)]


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
        """(qd, dqd, d qd/dt, d dqd/dt) at t, each (4,)."""
        i = int(t / self.h + 0.5)
        if i < len(self.t) and abs(self.t[i] - t) <= 1e-9 * self.h:
            table = self.right if side > 0 else self.left
            return table[0][i], table[1][i], table[2][i], table[3][i]
        eps = 0.0 if side > 0 else 1e-7 * self.h
        return tuple(x[0] for x in self._signals(np.array([t - eps])))


class ClosedLoop:
    """The right-hand side and Jacobian of the closed loop (see module docstring)."""

    def __init__(self, plant, controller: Controller, friction: Friction, reference) -> None:
        self.plant = plant
        self.controller = controller
        self.friction = friction
        self.reference = reference  # (t, side) -> (qd, dqd, d qd/dt, d dqd/dt), e.g. a table
        self.n = 4
        self.adaptive = controller.adaptive
        self.ny = 12 if self.adaptive else 8
        self._W: np.ndarray | None = None
        self._W_c = 0.0
        #: measurement noise added to q and dq as the controller sees them (held per
        #: step); None when there is none (the common case skips the two subtractions)
        self.noise_q: np.ndarray | None = None
        self.noise_dq: np.ndarray | None = None
        #: a held reference has zero time rates between its jumps: df/dt = 0
        self._held = getattr(getattr(reference, "reference", None), "mode", "") == "published"

    def _split(self, y):
        n = self.n
        return y[:n], y[n:2 * n], (y[2 * n:3 * n] if self.adaptive else None)

    def rhs(self, t: float, y: np.ndarray, side: int = 1) -> np.ndarray:
        """dy/dt at (t, y); ``side = -1`` takes the reference's left limit at t."""
        q, dq, tau_hat = self._split(y)
        qd, dqd, _, _ = self.reference(t, side)
        e, de = qd - q, dqd - dq
        if self.noise_q is not None:
            e, de = e - self.noise_q, de - self.noise_dq
        u = self.controller.torque(e, de, tau_hat)
        ddq = self.plant.aba(q, dq, u - self.friction.torque(dq))
        if self.adaptive:
            return np.concatenate((dq, ddq, self.controller.adaptation(e, de)))
        return np.concatenate((dq, ddq))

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
        u, du_de, du_dde, du_dth = ctrl.torque_and_partials(e, de, tau_hat)
        f, df = self.friction.torque_and_derivative(dq)
        ddq, A, B, minv = self.plant.aba_derivatives(q, dq, u - f)
        Aq = A - minv * du_de                  # d ddq / dq
        Av = B - minv * (du_dde + df)          # d ddq / d dq
        if self.adaptive:  # d ddq / d tau_hat (M^-1 itself unless u is clipped)
            Ath = minv if ctrl.torque_limit is None else minv * du_dth
            ds = ctrl.adaptation(e, de)
        else:
            Ath = ds = None
        if self._held:
            return dq, ddq, ds, Aq, Av, Ath, None, None
        ft_v = minv @ (du_de * rate_q + du_dde * rate_v)
        ft_t = ctrl.adaptation(rate_q, rate_v) if self.adaptive else None
        return dq, ddq, ds, Aq, Av, Ath, ft_v, ft_t

    def dfdt(self, t: float, y: np.ndarray) -> np.ndarray:
        """The explicit time derivative of f (through the reference), (ny,)."""
        _, _, _, _, _, _, ft_v, ft_t = self._linearise(t, y)
        if ft_v is None:  # a held reference
            return np.zeros(self.ny)
        parts = (np.zeros(self.n), ft_v) + ((ft_t,) if self.adaptive else ())
        return np.concatenate(parts)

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

    def _iteration_matrix(self, c: float) -> np.ndarray:
        """W = I - c J with the blocks that do not depend on the state filled in
        (cached per c): the dq row block and the adaptive row block."""
        if self._W is None or self._W_c != c:
            n = self.n
            W = np.eye(self.ny)
            W[:n, n:2 * n] = -c * np.eye(n)
            if self.adaptive:
                g = self.controller.gains
                W[2 * n:, :n] = np.diag(c * g.sigma * g.lam)
                W[2 * n:, n:2 * n] = c * g.sigma * np.eye(n)
            self._W, self._W_c = W, c
            # views of the state-dependent blocks, written in place every step
            self._W_q = W[n:2 * n, :n]
            self._W_v = W[n:2 * n, n:2 * n]
            self._W_t = W[n:2 * n, 2 * n:]
        return self._W

    def ros2_step(self, t: float, y: np.ndarray, h: float) -> np.ndarray:
        """One ROS2 step (:func:`~scara_pin.integrators.ros2_step`) with the analytic
        closed-loop Jacobian: W = I - gamma h J, whose constant blocks are cached, is
        factorised once (LAPACK getrf) and solved twice. The time derivative of f
        enters as W k1 = f + c f_t, W k2 = f2 - 2 k1 - c f_t (ROS2 on the autonomous
        system [y, t]), which keeps second order for the reference-driven loop.
        Equal to the generic dense step to round-off (tested)."""
        c = GAMMA * h
        W = self._iteration_matrix(c)
        dq, ddq, ds, Aq, Av, Ath, ft_v, ft_t = self._linearise(t, y)
        np.multiply(Aq, -c, out=self._W_q)
        np.subtract(_EYE4, c * Av, out=self._W_v)
        if self.adaptive:
            np.multiply(Ath, -c, out=self._W_t)
            f1 = np.concatenate((dq, ddq, ds))
        else:
            f1 = np.concatenate((dq, ddq))
        lu, piv, info = _dgetrf(W)
        if info != 0:
            raise ScaraPinError(f"ROS2 iteration matrix is singular at t = {t:.6g} s")
        if ft_v is None:  # a held reference: no time-derivative term
            k1 = _dgetrs(lu, piv, f1)[0]
            k2 = _dgetrs(lu, piv, self.rhs(t + h, y + h * k1, -1) - 2.0 * k1)[0]
        else:
            parts = (_ZERO4, c * ft_v, c * ft_t) if self.adaptive else (_ZERO4, c * ft_v)
            cft = np.concatenate(parts)
            k1 = _dgetrs(lu, piv, f1 + cft)[0]
            k2 = _dgetrs(lu, piv, self.rhs(t + h, y + h * k1, -1) - 2.0 * k1 - cft)[0]
        return y + h * (1.5 * k1 + 0.5 * k2)

    def rk4_step(self, t: float, y: np.ndarray, h: float) -> np.ndarray:
        """One classical RK4 step; the last stage takes the reference's left limit."""
        f = self.rhs
        k1 = f(t, y)
        k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = f(t + h, y + h * k3, -1)
        return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def outputs(self, t: np.ndarray, Y: np.ndarray, reference: JointReference, *,
                noise_q=0.0, noise_dq=0.0):
        """Reference, control torque and friction torque at stored samples (time-first).
        ``noise_q``/``noise_dq`` (N, 4): the measurement noise the controller saw."""
        table = self.reference
        qd, dqd = table.many(t) if hasattr(table, "many") else reference.evaluate(t)[:2]
        q, dq = Y[:, :4], Y[:, 4:8]
        tau_hat = Y[:, 8:12] if self.adaptive else np.zeros_like(q)
        u = self.controller.torque(qd - q - noise_q, dqd - dq - noise_dq,
                                   tau_hat if self.adaptive else None)
        return qd, dqd, u, tau_hat, self.friction.torque(dq)


class SampledDataLoop:
    """Sampled-data control: the controller runs every ``Tc`` seconds on the measured
    state (with noise) and holds u (zero-order hold); the plant is integrated between
    samples by ROS2 with the plant-only Jacobian. The adaptive law is integrated at the
    controller rate, tau_hat[k+1] = tau_hat[k] + Tc sigma s[k] (forward Euler, as a
    digital controller would)."""

    def __init__(self, loop: ClosedLoop, Tc: float, steps_per_sample: int, rng,
                 noise: tuple[np.ndarray, np.ndarray]) -> None:
        self.loop = loop
        self.Tc = Tc
        self.m = steps_per_sample
        self.rng = rng
        self.noise = noise
        self.u = np.zeros(4)
        self.k = 0
        self.log_t: list[float] = []
        self.log_u: list[np.ndarray] = []

    def _measure(self):
        sq, sdq = self.noise
        if not (np.any(sq) or np.any(sdq)):
            return _ZERO4, _ZERO4
        return self.rng.normal(0.0, 1.0, 4) * sq, self.rng.normal(0.0, 1.0, 4) * sdq

    def rhs(self, t: float, y: np.ndarray, side: int = 1) -> np.ndarray:
        n = 4
        q, dq = y[:n], y[n:2 * n]
        ddq = self.loop.plant.aba(q, dq, self.u - self.loop.friction.torque(dq))
        return np.concatenate((dq, ddq, np.zeros(len(y) - 2 * n)))

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        n = 4
        q, dq = y[:n], y[n:2 * n]
        f, df = self.loop.friction.torque_and_derivative(dq)
        _, A, B, minv = self.loop.plant.aba_derivatives(q, dq, self.u - f)
        J = np.zeros((len(y), len(y)))
        J[:n, n:2 * n] = np.eye(n)
        J[n:2 * n, :n] = A
        J[n:2 * n, n:2 * n] = B - minv * df
        return J

    def step(self, t: float, y: np.ndarray, h: float) -> np.ndarray:
        from .integrators import ros2_step

        if self.k % self.m == 0:  # a control instant
            loop = self.loop
            nq, ndq = self._measure()
            q, dq, tau_hat = loop._split(y)
            qd, dqd, _, _ = loop.reference(t)
            e, de = qd - q - nq, dqd - dq - ndq
            self.u = loop.controller.torque(e, de, tau_hat)
            self.log_t.append(t)
            self.log_u.append(self.u.copy())
            if loop.adaptive:
                y = y.copy()
                y[8:12] += self.Tc * loop.controller.adaptation(e, de)
        self.k += 1
        return ros2_step(self.rhs, t, y, h, self.jacobian)

    def held_u(self, t: np.ndarray) -> np.ndarray:
        """The held control torque at times t (N, 4)."""
        idx = np.searchsorted(np.array(self.log_t), t, side="right") - 1
        return np.array(self.log_u)[np.clip(idx, 0, len(self.log_u) - 1)]
