"""The closed loop (plant + friction + controller) and ``simulate(...)``.

State y = [q (4), dq (4), tau_hat (4, APD-SMC only)], and

    dy/dt = [dq;  aba(q, dq, u - f(dq));  sigma s]

with u the controller torque and f the friction torque (``M ddq = u - f - C dq - G``).
The closed-loop Jacobian used by the implicit scheme is assembled from
Pinocchio's ABA derivatives (A = d ddq/dq, B = d ddq/d dq, M^-1) and the
controller's and friction's own partials (DESIGN section 7):

    d ddq/dq = A - M^-1 diag(du/de),   d ddq/d dq = B - M^-1 diag(du/d de + df/d dq),
    d ddq/d tau_hat = M^-1,   d(sigma s)/dq = -sigma lambda,  d(sigma s)/d dq = -sigma.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg.lapack import dgetrf as _dgetrf
from scipy.linalg.lapack import dgetrs as _dgetrs

from .controllers import THESIS_GAINS, Controller, Gains
from .friction import Friction, FrictionParams
from .integrators import GAMMA, METHODS, DivergenceError, integrate_fixed, rk4_max_stable_step
from .kinematics import analytic_fk, fk
from .model import Robot, load_robot
from .params import PUBLISHED_GRAVITY, ScaraPinError
from .plant import PinocchioPlant
from .trajectory import JointReference, Trajectory, get_trajectory, make_reference
from .validation import choice, positive

#: The conventions switch: ``published`` reproduces the study's setup.
CONVENTIONS: dict[str, dict[str, Any]] = {
    "published": {"friction": "published", "reference": "published",
                  "task_frame": "published", "gravity": PUBLISHED_GRAVITY},
    "physical": {"friction": "dissipative", "reference": "analytic",
                 "task_frame": "urdf", "gravity": 9.81},
}
#: The published reference's sample spacing, T / (N - 1) with N = 2000, T = 2 s.
PUBLISHED_SAMPLE_DT = 2.0 / 1999.0
#: Default steps [s]. ``published``: half the sample spacing, so that the held
#: reference's jumps (at (j + 1/2) dt_s) fall on step boundaries and every
#: second stored state is a sample time of the code's ``tspan``; 0.5 ms otherwise.
DEFAULT_DT = {"published": PUBLISHED_SAMPLE_DT / 2.0, "physical": 5e-4}
_EYE4 = np.eye(4)
_ZERO4 = np.zeros(4)
#: Fixed-step schemes, and ``scipy`` (solve_ivp, variable step, for verification).
INTEGRATORS = (*METHODS, "scipy")
_STATE_NAMES = [f"{k}[{j + 1}]" for k in ("q", "dq", "tau_hat") for j in range(4)]


class _ReferenceTable:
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
        self.reference = reference  # callable t -> (qd, dqd)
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


@dataclass(frozen=True)
class SimulationResult:
    """One simulation, time-first arrays at the stored samples.

    t (N,) [s]; q, dq, qd, dqd (N, 4) [rad, m, rad/s, m/s]; u, tau_hat, friction
    (N, 4) [N m, N]; p, p_ref (N, 3) tool-axis position and its reference [m] in the
    URDF frame (``FK(q)`` and ``FK(qd)``); settings: what produced it.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    qd: np.ndarray
    dqd: np.ndarray
    u: np.ndarray
    tau_hat: np.ndarray
    friction: np.ndarray
    p: np.ndarray
    p_ref: np.ndarray
    settings: dict

    ARRAYS = ("t", "q", "dq", "qd", "dqd", "u", "tau_hat", "friction", "p", "p_ref")

    @property
    def e(self) -> np.ndarray:
        """Joint tracking error qd - q (N, 4)."""
        return self.qd - self.q

    def task_positions(self, frame: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(p, p_ref) in ``frame`` ("urdf" | "published"; default: the run's task frame)."""
        from .kinematics import to_published_frame

        frame = frame or self.settings.get("task_frame", "urdf")
        choice(frame, ("urdf", "published"), "task frame")
        if frame == "published":
            return to_published_frame(self.p), to_published_frame(self.p_ref)
        return self.p, self.p_ref

    def save(self, path: str | Path) -> Path:
        """Write the run to ``path`` (.npz); written whole or not at all."""
        path = Path(path)
        if path.suffix != ".npz":
            raise ScaraPinError(f"save path must end in .npz, got {str(path)!r}")
        tmp = path.with_name(path.name + ".part.npz")
        np.savez_compressed(tmp, settings=np.array(json.dumps(self.settings)),
                            **{k: getattr(self, k) for k in self.ARRAYS})
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        path = Path(path)
        if not path.is_file():
            raise ScaraPinError(f"no simulation file {str(path)!r}")
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in cls.ARRAYS}
                settings = json.loads(str(z["settings"]))
        except (KeyError, ValueError, OSError) as exc:
            raise ScaraPinError(f"{str(path)!r} is not a scara-pin simulation file: {exc}") \
                from None
        return cls(**arrays, settings=settings)

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series as CSV, one row per sample (SI units: s, rad or m,
        rad/s or m/s, N m or N); written whole or not at all."""
        path = Path(path)
        header, blocks = ["t_s"], [self.t[:, None]]
        for name in ("q", "qd", "dq", "dqd", "u", "tau_hat", "friction"):
            header += [f"{name}{j + 1}" for j in range(4)]
            blocks.append(getattr(self, name))
        for name in ("p", "p_ref"):
            header += [f"{name}_{a}_m" for a in "xyz"]
            blocks.append(getattr(self, name))
        tmp = path.with_name(path.name + ".part")
        np.savetxt(tmp, np.hstack(blocks), delimiter=",", header=",".join(header), comments="")
        tmp.replace(path)
        return path


class _WallClockExceeded(Exception):
    def __init__(self, t: float) -> None:
        self.t = t


def integrate_scipy(loop: ClosedLoop, y0: np.ndarray, t_out: np.ndarray, *,
                    method: str = "Radau", rtol: float = 1e-5, atol: float = 1e-8,
                    max_wall_s: float = 180.0,
                    use_jacobian: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Variable-step reference with ``scipy.integrate.solve_ivp``, sampled at ``t_out``.

    The implicit methods get the analytic closed-loop Jacobian unless
    ``use_jacobian`` is False (then scipy differences f). For verification on
    smooth cases: raises ScaraPinError when it fails or runs longer than ``max_wall_s``.
    """
    from scipy.integrate import solve_ivp

    deadline = time.perf_counter() + max_wall_s

    def fun(t, y):
        if time.perf_counter() > deadline:
            raise _WallClockExceeded(t)
        return loop.rhs(t, y)

    implicit = method in ("Radau", "BDF", "LSODA")
    try:
        sol = solve_ivp(fun, (t_out[0], t_out[-1]), y0, method=method, t_eval=t_out,
                        jac=loop.jacobian if implicit and use_jacobian else None,
                        rtol=rtol, atol=atol)
    except _WallClockExceeded as stop:
        raise ScaraPinError(
            f"solve_ivp ({method}, rtol {rtol:g}) did not finish within {max_wall_s:g} s "
            f"of wall time (it reached t = {stop.t:.4g} s of {t_out[-1]:g} s)"
        ) from None
    if not sol.success:
        raise DivergenceError(f"solve_ivp ({method}) failed at t = {sol.t[-1]:.6g} s: "
                              f"{sol.message} (a discontinuous right-hand side, e.g. sign(dq) "
                              "friction, stops variable-step solvers: use a smooth friction "
                              "sign, smooth_eps / --smooth-friction)")
    return sol.t, sol.y.T


def _resolve_robot(robot, preset, params, gravity, payload) -> Robot:
    if isinstance(robot, Robot):
        return robot
    return load_robot(robot, preset=preset, params=params, gravity=gravity, payload=payload)


def rk4_substeps(loop: ClosedLoop, y0: np.ndarray, dt: float, max_substeps: int) -> int:
    """Substeps per dt that make RK4 stable for the closed-loop spectrum at t = 0.

    Raises ScaraPinError naming the step the problem needs when more than
    ``max_substeps`` would be required.
    """
    eig = np.linalg.eigvals(loop.jacobian(0.0, y0))
    h_max = 0.9 * rk4_max_stable_step(eig)
    n = max(1, math.ceil(dt / h_max - 1e-12)) if math.isfinite(h_max) else 1
    if n > max_substeps:
        fastest = eig[np.argmax(np.abs(eig))]
        raise ScaraPinError(
            f"RK4 is unstable at dt = {dt:.3g} s: the closed loop's fastest eigenvalue is "
            f"{fastest.real:.3g}{fastest.imag:+.3g}j 1/s, so RK4 needs dt <= {h_max:.3g} s "
            f"({n} substeps; the limit is {max_substeps}). Use integrator 'ros2' "
            "(L-stable), a smaller dt, or allow more substeps"
        )
    return n


@dataclass
class _Setup:
    """Everything one run needs before its integration (shared by simulate and batches)."""

    robot: Robot
    traj: Trajectory
    ctrl: Controller
    fric: Friction
    ref: JointReference
    ref_mode: str
    plant: Any
    conv: dict
    conventions: str
    integrator: str
    dt: float
    T: float
    n_steps: int
    store_every: int
    y0: np.ndarray
    substeps: int
    loop: ClosedLoop


def _setup(robot, trajectory, controller, *, conventions, preset, params, payload, gains,
           torque_limit, friction, friction_params, reference, integrator, dt,
           rk4_max_substeps, plant, elbow, t_end, warn) -> _Setup:
    choice(conventions, CONVENTIONS, "conventions")
    conv = CONVENTIONS[conventions]
    choice(integrator, INTEGRATORS, "integrator")
    dt = positive(DEFAULT_DT[conventions] if dt is None else dt, "dt")
    if not isinstance(rk4_max_substeps, int) or rk4_max_substeps < 1:
        raise ScaraPinError(f"rk4_max_substeps must be an integer >= 1, got {rk4_max_substeps!r}")
    rob = _resolve_robot(robot, preset, params, conv["gravity"], payload)
    traj = get_trajectory(trajectory) if isinstance(trajectory, str) else trajectory
    ctrl = controller if isinstance(controller, Controller) else \
        Controller(controller, gains, torque_limit)
    if isinstance(friction, Friction):
        fric = friction
    else:
        fric = Friction(friction or conv["friction"], friction_params or FrictionParams())
    ref_mode = reference or conv["reference"]
    ref = make_reference(rob, traj, ref_mode, elbow=elbow, warn=warn)
    plant = plant if plant is not None else PinocchioPlant(rob)

    T = traj.duration if t_end is None else positive(t_end, "t_end")
    n_steps = int(math.ceil(T / dt - 1e-9))
    # Store at the published reference's sample times when the step divides them.
    store_every = 1
    if ref_mode == "published":
        ratio = (ref.samples_t[1] - ref.samples_t[0]) / dt
        if ratio >= 1 and abs(ratio - round(ratio)) < 1e-6 and n_steps % round(ratio) == 0:
            store_every = int(round(ratio))
    y0 = np.zeros(12 if ctrl.adaptive else 8)
    qd0, dqd0, _ = ref.evaluate([0.0])
    y0[:4], y0[4:8] = qd0[0], dqd0[0]
    # RK4's stability check needs the loop; the table's resolution depends on substeps.
    probe = ClosedLoop(plant, ctrl, fric, _ReferenceTable(ref, dt, dt))
    substeps = rk4_substeps(probe, y0, dt, rk4_max_substeps) if integrator == "rk4" else 1
    h_table = dt / substeps / (2 if integrator == "rk4" else 1)
    loop = ClosedLoop(plant, ctrl, fric, _ReferenceTable(ref, h_table, n_steps * dt))

    return _Setup(rob, traj, ctrl, fric, ref, ref_mode, plant, conv, conventions, integrator,
                  dt, T, n_steps, store_every, y0, substeps, loop)


def _result(su: _Setup, t: np.ndarray, Y: np.ndarray, wall: float, *, dt_run: float,
            extra: dict, u: np.ndarray | None = None, noise_q=0.0,
            noise_dq=0.0) -> SimulationResult:
    """The frozen result of an integrated run, with the settings that produced it."""
    qd, dqd, u_cont, tau_hat, f = su.loop.outputs(t, Y, su.ref, noise_q=noise_q,
                                                  noise_dq=noise_dq)
    rob, ctrl, fric = su.robot, su.ctrl, su.fric
    settings = {
        "robot": rob.name,
        "preset": rob.params.preset if rob.params else None,
        "payload_kg": rob.params.payload if rob.params else 0.0,
        "gravity": float(-rob.model.gravity.linear[2]),
        "trajectory": su.traj.name,
        "controller": ctrl.kind,
        "gains": ctrl.gains.as_dict(),
        "torque_limit": None if ctrl.torque_limit is None else ctrl.torque_limit.tolist(),
        "friction": fric.model,
        "friction_params": dataclasses.asdict(fric.params),
        "reference": su.ref_mode,
        "task_frame": su.conv["task_frame"],
        "conventions": su.conventions,
        "integrator": su.integrator,
        "dt": dt_run,
        "substeps": su.substeps,
        "store_every": su.store_every,
        **extra,
        "plant": getattr(su.plant, "name", type(su.plant).__name__),
        "wall_time_s": wall,
        "closest_sin_elbow": su.ref.closest.sin_elbow,
    }
    # tool positions: the closed form for the SCARAs (equal to Pinocchio's FK to 1e-12,
    # tested; vectorised), Pinocchio's FK otherwise
    position = analytic_fk if rob.is_scara else fk
    return SimulationResult(
        t=t, q=Y[:, :4], dq=Y[:, 4:8], qd=qd, dqd=dqd, u=u_cont if u is None else u,
        tau_hat=tau_hat, friction=f, p=position(rob, Y[:, :4])[:, :3],
        p_ref=position(rob, qd)[:, :3], settings=settings,
    )


def simulate(
    robot: str | Robot = "rprr",
    trajectory: str | Trajectory = "linear-1",
    controller: str | Controller = "apd-smc",
    *,
    conventions: str = "physical",
    preset: str = "thesis",
    params=None,
    payload: float | None = None,
    gains: Gains = THESIS_GAINS,
    torque_limit=None,
    friction: str | Friction | None = None,
    friction_params: FrictionParams | None = None,
    reference: str | None = None,
    integrator: str = "ros2",
    dt: float | None = None,
    rk4_max_substeps: int = 1,
    plant=None,
    elbow: int = +1,
    t_end: float | None = None,
    scipy_options: dict | None = None,
    control_rate: float | None = None,
    noise_q=0.0,
    noise_dq=0.0,
    seed: int = 0,
    warn: bool = True,
    progress=None,
) -> SimulationResult:
    """Simulate one robot tracking one trajectory under one controller.

    Parameters
    ----------
    robot : "rprr" | "rrpr" | Robot
    trajectory : a study case ("linear-1", "linear-2", "circle-1", "circle-2") or a Trajectory
    controller : "pd" | "pd-smc" | "apd-smc" | Controller
    conventions : "physical" (default: dissipative friction, analytic reference,
        g = 9.81) or "published" (the study's: published friction sign, held
        sampled reference, the code's frame for task errors, g = 9.8). The
        options below override single items.
    friction : "published" | "dissipative" | "none" | Friction
    reference : "analytic" | "published"
    integrator : "ros2" (L-stable, default), "rk4" (checked for stability first;
        ``rk4_max_substeps`` > 1 lets it substep instead of failing), or "scipy"
        (solve_ivp, variable step, for verification; ``scipy_options`` go to
        :func:`integrate_scipy`; dt then sets only the output samples)
    dt : step [s]; default: 2/1999 s (published) or 0.5 ms (physical)
    plant : an object with ``aba``/``aba_derivatives`` (default: Pinocchio)
    t_end : final time [s] (default: the trajectory's duration; the reference holds
        its end point after it)
    control_rate : sampled-data control at this rate [Hz] (zero-order hold, plant
        integrated between samples); None = continuous control
    noise_q, noise_dq : standard deviation of Gaussian measurement noise on q and dq
        (scalar or per joint) [rad, m, rad/s, m/s]; drawn per control sample
        (sampled-data) or per integration step (continuous), seeded by ``seed``
    warn : emit a SingularPathWarning when the path passes near a singularity
    progress : callable(fraction) called during the run
    """
    su = _setup(robot, trajectory, controller, conventions=conventions, preset=preset,
                params=params, payload=payload, gains=gains, torque_limit=torque_limit,
                friction=friction, friction_params=friction_params, reference=reference,
                integrator=integrator, dt=dt, rk4_max_substeps=rk4_max_substeps, plant=plant,
                elbow=elbow, t_end=t_end, warn=warn)
    ctrl, fric, ref, plant = su.ctrl, su.fric, su.ref, su.plant
    dt, T, n_steps, store_every = su.dt, su.T, su.n_steps, su.store_every
    y0, substeps, loop = su.y0, su.substeps, su.loop
    t0 = time.perf_counter()
    sq = np.broadcast_to(np.asarray(noise_q, dtype=float), (4,)).copy()
    sdq = np.broadcast_to(np.asarray(noise_dq, dtype=float), (4,)).copy()
    if not (np.all(np.isfinite(sq)) and np.all(np.isfinite(sdq))) or np.any(sq < 0) \
            or np.any(sdq < 0):
        raise ScaraPinError("noise_q and noise_dq must be finite standard deviations >= 0")
    noisy = bool(np.any(sq) or np.any(sdq))
    rng = np.random.default_rng(seed)
    sampled = None
    if control_rate is not None:
        rate = positive(control_rate, "control_rate")
        if integrator != "ros2":
            raise ScaraPinError("sampled-data control runs with integrator 'ros2'")
        Tc = 1.0 / rate
        m = max(1, int(math.ceil(Tc / dt - 1e-9)))
        h = Tc / m
        n_steps = int(math.ceil(T / h - 1e-9))
        loop = ClosedLoop(plant, ctrl, fric, _ReferenceTable(ref, h, n_steps * h))
        sampled = SampledDataLoop(loop, Tc, m, rng, (sq, sdq))
        ratio = dt / h
        store_every = int(round(ratio)) if abs(ratio - round(ratio)) < 1e-9 and ratio >= 1 else 1
        dt_run = h
    else:
        dt_run = dt
    t0 = time.perf_counter()
    noise_log: list = []
    if sampled is not None:
        t, Y = integrate_fixed(sampled.step, 0.0, y0, dt_run, n_steps, store_every=store_every,
                               names=_STATE_NAMES, label=f"sampled-data control at {rate:g} Hz",
                               progress=progress)
    elif integrator == "scipy":
        if noisy:
            raise ScaraPinError("measurement noise needs a fixed-step integrator")
        t_out = np.arange(0, n_steps + 1, store_every) * dt
        t, Y = integrate_scipy(loop, y0, t_out, **(scipy_options or {}))
    else:
        base = loop.ros2_step if integrator == "ros2" else loop.rk4_step
        step = base
        if noisy:
            def step(t, y, h):  # noise held over each step
                loop.noise_q = rng.normal(0.0, 1.0, 4) * sq
                loop.noise_dq = rng.normal(0.0, 1.0, 4) * sdq
                noise_log.append((loop.noise_q, loop.noise_dq))
                return base(t, y, h)
        t, Y = integrate_fixed(step, 0.0, y0, dt, n_steps, substeps=substeps,
                               names=_STATE_NAMES, store_every=store_every, label=integrator,
                               progress=progress)
    wall = time.perf_counter() - t0
    extra = {"control_rate": control_rate, "noise_q": sq.tolist(), "noise_dq": sdq.tolist(),
             "seed": seed}
    if noise_log:  # the noise of the step that starts at each stored sample
        k = np.minimum(np.round(t / dt).astype(int), len(noise_log) - 1)
        nq = np.array([noise_log[i][0] for i in k])
        ndq = np.array([noise_log[i][1] for i in k])
        return _result(su, t, Y, wall, dt_run=dt_run, extra=extra, noise_q=nq, noise_dq=ndq)
    if sampled is not None:
        su.loop = loop
        return _result(su, t, Y, wall, dt_run=dt_run, extra=extra, u=sampled.held_u(t))
    return _result(su, t, Y, wall, dt_run=dt_run, extra=extra)
