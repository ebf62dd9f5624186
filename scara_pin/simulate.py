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

from .controllers import THESIS_GAINS, Controller, Gains
from .friction import Friction, FrictionParams
from .integrators import METHODS, integrate_fixed, rk4_max_stable_step
from .kinematics import fk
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
#: Default steps [s]: the code's sample spacing T/(N-1) for ``published`` (so the
#: stored samples are the code's ``tspan``), 0.5 ms otherwise.
DEFAULT_DT = {"published": 2.0 / 1999.0, "physical": 5e-4}
_STATE_NAMES = [f"{k}[{j + 1}]" for k in ("q", "dq", "tau_hat") for j in range(4)]


class _ReferenceTable:
    """The reference precomputed at every time the fixed-step scheme asks for."""

    def __init__(self, reference: JointReference, h_table: float, t_end: float) -> None:
        n = int(math.ceil(t_end / h_table - 1e-9)) + 2
        self.h = h_table
        self.t = np.arange(n) * h_table
        qd, dqd, _ = reference.evaluate(self.t)
        self.qd, self.dqd = qd, dqd
        self.reference = reference

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        i = int(t / self.h + 0.5)
        if i < len(self.t) and abs(self.t[i] - t) <= 1e-9 * self.h:
            return self.qd[i], self.dqd[i]
        qd, dqd, _ = self.reference.evaluate([t])
        return qd[0], dqd[0]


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

    def _split(self, y):
        n = self.n
        return y[:n], y[n:2 * n], (y[2 * n:3 * n] if self.adaptive else None)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        q, dq, tau_hat = self._split(y)
        qd, dqd = self.reference(t)
        e, de = qd - q, dqd - dq
        u = self.controller.torque(e, de, tau_hat)
        ddq = self.plant.aba(q, dq, u - self.friction.torque(dq))
        if self.adaptive:
            return np.concatenate((dq, ddq, self.controller.adaptation(e, de)))
        return np.concatenate((dq, ddq))

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        n = self.n
        q, dq, tau_hat = self._split(y)
        qd, dqd = self.reference(t)
        e, de = qd - q, dqd - dq
        ctrl = self.controller
        u = ctrl.torque(e, de, tau_hat)
        du_de, du_dde, du_dth = ctrl.partials(e, de, tau_hat)
        A, B, minv = self.plant.aba_derivatives(q, dq, u - self.friction.torque(dq))
        J = np.zeros((self.ny, self.ny))
        J[:n, n:2 * n] = np.eye(n)
        J[n:2 * n, :n] = A - minv * du_de
        J[n:2 * n, n:2 * n] = B - minv * (du_dde + self.friction.derivative(dq))
        if self.adaptive:
            J[n:2 * n, 2 * n:] = minv * du_dth
            g = ctrl.gains
            J[2 * n:, :n] = np.diag(-g.sigma * g.lam)
            J[2 * n:, n:2 * n] = -g.sigma * np.eye(n)
        return J

    def outputs(self, t: np.ndarray, Y: np.ndarray, reference: JointReference):
        """Reference, control torque and friction torque at stored samples (time-first)."""
        qd, dqd, _ = reference.evaluate(t)
        q, dq = Y[:, :4], Y[:, 4:8]
        tau_hat = Y[:, 8:12] if self.adaptive else np.zeros_like(q)
        u = np.array([self.controller.torque(a, b, c if self.adaptive else None)
                      for a, b, c in zip(qd - q, dqd - dq, tau_hat, strict=True)])
        return qd, dqd, u, tau_hat, self.friction.torque(dq)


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
        """Write the time series as CSV (one row per sample, SI units in the header)."""
        path = Path(path)
        cols = [("t_s", self.t[:, None])]
        for name, unit in (("q", ""), ("qd", ""), ("dq", ""), ("dqd", ""), ("u", ""),
                           ("tau_hat", ""), ("friction", "")):
            cols.append((name, getattr(self, name)))
        header, blocks = [], []
        for name, arr in cols:
            if arr.shape[1] == 1:
                header.append(name)
            else:
                header += [f"{name}{j + 1}" for j in range(arr.shape[1])]
            blocks.append(arr)
        for name, arr in (("p", self.p), ("p_ref", self.p_ref)):
            header += [f"{name}_{a}_m" for a in "xyz"]
            blocks.append(arr)
        tmp = path.with_name(path.name + ".part")
        np.savetxt(tmp, np.hstack(blocks), delimiter=",", header=",".join(header), comments="")
        tmp.replace(path)
        return path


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
    integrator : "ros2" (L-stable, default) or "rk4" (checked for stability first;
        ``rk4_max_substeps`` > 1 lets it substep instead of failing)
    dt : step [s]; default: 2/1999 s (published) or 0.5 ms (physical)
    plant : an object with ``aba``/``aba_derivatives`` (default: Pinocchio)
    progress : callable(fraction) called during the run
    """
    choice(conventions, CONVENTIONS, "conventions")
    conv = CONVENTIONS[conventions]
    choice(integrator, METHODS, "integrator")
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
    ref = make_reference(rob, traj, ref_mode, elbow=elbow, warn=False)
    plant = plant if plant is not None else PinocchioPlant(rob)

    T = traj.duration
    n_steps = int(math.ceil(T / dt - 1e-9))
    y0 = np.zeros(12 if ctrl.adaptive else 8)
    qd0, dqd0, _ = ref.evaluate([0.0])
    y0[:4], y0[4:8] = qd0[0], dqd0[0]
    # RK4's stability check needs the loop; the table's resolution depends on substeps.
    probe = ClosedLoop(plant, ctrl, fric, lambda t: tuple(x[0] for x in ref.evaluate([t])[:2]))
    substeps = rk4_substeps(probe, y0, dt, rk4_max_substeps) if integrator == "rk4" else 1
    h_table = dt / substeps / (2 if integrator == "rk4" else 1)
    loop = ClosedLoop(plant, ctrl, fric, _ReferenceTable(ref, h_table, n_steps * dt))

    t0 = time.perf_counter()
    t, Y = integrate_fixed(loop.rhs, 0.0, y0, dt, n_steps, method=integrator, jac=loop.jacobian,
                           substeps=substeps, names=_STATE_NAMES, progress=progress)
    wall = time.perf_counter() - t0
    qd, dqd, u, tau_hat, f = loop.outputs(t, Y, ref)
    settings = {
        "robot": rob.name,
        "preset": rob.params.preset if rob.params else None,
        "payload_kg": rob.params.payload if rob.params else 0.0,
        "gravity": float(-rob.model.gravity.linear[2]),
        "trajectory": traj.name,
        "controller": ctrl.kind,
        "gains": ctrl.gains.as_dict(),
        "torque_limit": None if ctrl.torque_limit is None else ctrl.torque_limit.tolist(),
        "friction": fric.model,
        "friction_params": dataclasses.asdict(fric.params),
        "reference": ref_mode,
        "task_frame": conv["task_frame"],
        "conventions": conventions,
        "integrator": integrator,
        "dt": dt,
        "substeps": substeps,
        "plant": getattr(plant, "name", type(plant).__name__),
        "wall_time_s": wall,
        "closest_sin_elbow": ref.closest.sin_elbow,
    }
    return SimulationResult(
        t=t, q=Y[:, :4], dq=Y[:, 4:8], qd=qd, dqd=dqd, u=u, tau_hat=tau_hat, friction=f,
        p=fk(rob, Y[:, :4])[:, :3], p_ref=fk(rob, qd)[:, :3], settings=settings,
    )
