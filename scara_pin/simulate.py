"""``simulate(...)``: one robot, one trajectory, one controller, integrated.

The pieces: :mod:`scara_pin.closed_loop` (the loop, its Jacobian and steps),
:mod:`scara_pin.integrators` (the fixed-step schemes), :mod:`scara_pin.result`
(the frozen result). Here: the conventions switch, the defaults, the set-up of a
run, the variable-step scipy reference, and ``simulate`` itself.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .closed_loop import ClosedLoop, ReferenceTable
from .controllers import THESIS_GAINS, Controller, Gains
from .engine import Engine
from .friction import Friction, FrictionParams
from .integrators import METHODS, DivergenceError, rk4_max_stable_step
from .kinematics import analytic_fk, fk
from .model import Robot, load_robot
from .params import PUBLISHED_GRAVITY, ScaraPinError
from .plant import PinocchioPlant
from .result import SimulationResult
from .trajectory import JointReference, Trajectory, get_trajectory, make_reference
from .validation import choice, positive

__all__ = ["CONVENTIONS", "DEFAULT_DT", "INTEGRATORS", "ClosedLoop", "SimulationResult",
           "integrate_scipy", "rk4_substeps", "simulate"]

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
#: Fixed-step schemes, and ``scipy`` (solve_ivp, variable step, for verification).
INTEGRATORS = (*METHODS, "scipy")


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
    substeps = 1
    if integrator == "rk4":
        probe = ClosedLoop(plant, ctrl, fric, ReferenceTable(ref, dt, dt))
        substeps = rk4_substeps(probe, y0, dt, rk4_max_substeps)
    h_table = dt / substeps / (2 if integrator == "rk4" else 1)
    loop = ClosedLoop(plant, ctrl, fric, ReferenceTable(ref, h_table, n_steps * dt))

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
    sq = np.broadcast_to(np.asarray(noise_q, dtype=float), (4,)).copy()
    sdq = np.broadcast_to(np.asarray(noise_dq, dtype=float), (4,)).copy()
    if not (np.all(np.isfinite(sq)) and np.all(np.isfinite(sdq))) or np.any(sq < 0) \
            or np.any(sdq < 0):
        raise ScaraPinError("noise_q and noise_dq must be finite standard deviations >= 0")
    noisy = bool(np.any(sq) or np.any(sdq))
    rng = np.random.default_rng(seed)
    scale = np.stack([sq, sdq])  # (2, n)
    rates = su.ref_mode != "published"
    y0 = np.zeros(12)
    y0[:len(su.y0)] = su.y0
    t0 = time.perf_counter()
    noise = None
    u_held = None
    if control_rate is not None:
        rate = positive(control_rate, "control_rate")
        if integrator != "ros2":
            raise ScaraPinError("sampled-data control runs with integrator 'ros2'")
        Tc = 1.0 / rate
        m = max(1, int(math.ceil(Tc / dt - 1e-9)))
        h = Tc / m
        n_steps = int(math.ceil(T / h - 1e-9))
        loop = ClosedLoop(plant, ctrl, fric, ReferenceTable(ref, h, n_steps * h))
        ratio = dt / h
        store_every = int(round(ratio)) if abs(ratio - round(ratio)) < 1e-9 and ratio >= 1 else 1
        dt_run = h
        if noisy:
            noise = rng.normal(0.0, 1.0, (-(-n_steps // m), 2, 4)) * scale
        engine = Engine(plant, ctrl, fric, loop.reference, n=4, rates=rates)
        run = engine.run(y0, h, n_steps, store_every=store_every, noise=noise,
                         control_every=m, label=f"sampled-data control at {rate:g} Hz",
                         progress=progress)
        t, Y, u_held = run.t, run.Y, run.u_held
        noise = None  # the result's u is the held torque; it needs no noise
    elif integrator == "scipy":
        dt_run = dt
        if noisy:
            raise ScaraPinError("measurement noise needs a fixed-step integrator")
        t_out = np.arange(0, n_steps + 1, store_every) * dt
        t, Y = integrate_scipy(loop, su.y0, t_out, **(scipy_options or {}))
    else:
        dt_run = dt
        if noisy:
            noise = rng.normal(0.0, 1.0, (n_steps * substeps, 2, 4)) * scale
        engine = Engine(plant, ctrl, fric, loop.reference, n=4, rates=rates)
        run = engine.run(y0, dt, n_steps, integrator=integrator, substeps=substeps,
                         store_every=store_every, noise=noise, label=integrator,
                         progress=progress)
        t, Y = run.t, run.Y
    wall = time.perf_counter() - t0
    extra = {"control_rate": control_rate, "noise_q": sq.tolist(), "noise_dq": sdq.tolist(),
             "seed": seed}
    if noise is not None:  # the noise of the step that starts at each stored sample
        k = np.minimum(np.round(t / dt).astype(int) * substeps, len(noise) - 1)
        return _result(su, t, Y, wall, dt_run=dt_run, extra=extra, noise_q=noise[k, 0],
                       noise_dq=noise[k, 1])
    if u_held is not None:
        su.loop = loop
        instants = (np.arange(len(u_held)) * m) * dt_run  # the control instants, as k h
        idx = np.minimum(np.searchsorted(instants, t, side="right") - 1, len(u_held) - 1)
        return _result(su, t, Y, wall, dt_run=dt_run, extra=extra, u=u_held[np.maximum(idx, 0)])
    return _result(su, t, Y, wall, dt_run=dt_run, extra=extra)
