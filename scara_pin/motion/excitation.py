"""Exciting trajectories for identification: a finite Fourier series per joint whose
coefficients minimise the condition number of the stacked base regressor.

Per joint j, with w = 2 pi ``base_hz`` and L harmonics (Swevers et al., 1997):

    q_j(t)  = q0_j + sum_l [a_jl sin(l w t) - b_jl cos(l w t)] / (l w) + sum_l b_jl / (l w)
    dq_j(t) = sum_l a_jl cos(l w t) + b_jl sin(l w t)

so q_j(0) = q0_j; with sum_l a_jl = 0 and sum_l l b_jl = 0 the motion starts and ends
(after whole periods) at rest with zero acceleration. The coefficients minimise
log cond(W_base) over ``samples`` instants of one period (W_base: the base columns of
:func:`~scara_pin.dynamics.identification.regressor`, friction included), subject at
every instant to the joint limits (less ``margin``), ``speed_fraction`` of the actuators'
speed limits, and ``torque_fraction`` of their peak torques by inverse dynamics (SLSQP,
scipy.optimize, finite-difference gradients; seeded start); then checked on an instant grid
20 times as fine, the amplitude shrunk by steps of 2 % until every bound holds there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..core.errors import ScaraPinError
from ..core.validation import count, positive
from ..dynamics.identification import base_parameters, regressor
from ..dynamics.terms import inverse_dynamics
from ..model.robot import Robot, as_robot, joint_range
from .trajectory import JointTrajectory

#: Defaults: harmonics, fundamental [Hz], periods, instants per period.
HARMONICS = 3
BASE_HZ = 0.5
SAMPLES = 60
#: Shares of the actuators' speed and peak torque the motion may use, and the distance
#: kept from each joint limit [rad, m] (revolute joints without limits: within +-pi).
SPEED_FRACTION = 0.6
TORQUE_FRACTION = 0.6
MARGIN = {"rad": 0.05, "m": 0.01}
#: Speeds [rad/s, m/s] of a robot without actuators.
IDEAL_SPEED = {"rad": 3.0, "m": 0.5}


@dataclass(frozen=True, eq=False)
class FourierTrajectory(JointTrajectory):
    """A finite Fourier series per joint (module docstring), repeated ``periods`` times,
    then held at rest at q0. a, b : (n, L) [rad/s, m/s]; base_hz [Hz]."""

    a: np.ndarray = None
    b: np.ndarray = None
    base_hz: float = BASE_HZ
    periods: int = 1
    condition: float = float("nan")

    def joint(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, dq, ddq), each (N, n), at times t (N,) [s]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        inside = (t >= 0) & (t <= self.duration)
        return fourier(np.where(inside, t, 0.0), np.asarray(self.q_start), self.a, self.b,
                       self.base_hz, rest=~inside)


def fourier(t, q0, a, b, base_hz, rest=None):
    """q, dq, ddq (N, n) of the series at times t (N,); rows of ``rest`` at q0, at rest."""
    w = 2 * np.pi * base_hz
    L = a.shape[1]
    lw = w * np.arange(1, L + 1)
    x = np.outer(t, lw)  # (N, L)
    s, c = np.sin(x), np.cos(x)
    q = q0 + (s / lw) @ a.T - (c / lw) @ b.T + (b / lw).sum(axis=1)
    dq = c @ a.T + s @ b.T
    ddq = (-s * lw) @ a.T + (c * lw) @ b.T
    if rest is not None:
        q[rest], dq[rest], ddq[rest] = q0, 0.0, 0.0
    return q, dq, ddq


def exciting_trajectory(robot: Robot, *, q0=None, harmonics: int = HARMONICS,
                        base_hz: float = BASE_HZ, periods: int = 1,
                        samples: int = SAMPLES, speed_fraction: float = SPEED_FRACTION,
                        torque_fraction: float = TORQUE_FRACTION, seed: int = 0,
                        max_iterations: int = 200) -> FourierTrajectory:
    """An exciting trajectory for :func:`~scara_pin.dynamics.identification.identify` on
    ``robot`` (module docstring); its ``condition`` is the condition number reached.

    q0 : (n,) the centre and start [rad, m] (default: the middle of each joint's range,
    0 for an unlimited revolute joint)
    harmonics, base_hz : L and the fundamental [Hz]; the period is 1 / base_hz
    periods : whole periods to run
    samples : instants per period at which the objective and the constraints are taken
    speed_fraction, torque_fraction : the shares of the actuators' limits it may use
    seed : the seed of the optimiser's start
    max_iterations : SLSQP's iteration limit
    """
    robot = as_robot(robot)
    L = count(harmonics, "harmonics", high=20)
    base_hz = positive(base_hz, "base_hz [Hz]", high=100.0)
    periods = count(periods, "periods", high=1000)
    N = count(samples, "samples", low=8, high=10_000)
    positive(speed_fraction, "speed_fraction", high=1.0)
    positive(torque_fraction, "torque_fraction", high=1.0)
    n = robot.nv
    lo, hi = joint_range(robot.model)
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    margin = np.array([MARGIN[u] for u in robot.joint_units])
    lo, hi = lo + margin, hi - margin
    if q0 is None:
        q0 = 0.5 * (lo + hi)
    q0 = np.asarray(q0, dtype=float)
    if q0.shape != (n,) or not np.all(np.isfinite(q0)) or np.any(q0 < lo) or np.any(q0 > hi):
        raise ScaraPinError(f"q0 must be {n} finite values inside the joint limits less the "
                            f"margin, [{np.round(lo, 3).tolist()}, {np.round(hi, 3).tolist()}]")
    if robot.actuators:
        v_max = speed_fraction * np.array([a.speed_limit for a in robot.actuators])
        t_max = torque_fraction * np.array([a.torque_limit for a in robot.actuators])
    else:
        v_max = speed_fraction * np.array([IDEAL_SPEED[u] for u in robot.joint_units])
        t_max = None
    base = base_parameters(robot)
    t = np.arange(N) / (N * base_hz)
    ls = np.arange(1, L + 1)

    def unpack(x):
        return x[:n * L].reshape(n, L), x[n * L:].reshape(n, L)

    def objective(x):
        q, dq, ddq = fourier(t, q0, *unpack(x), base_hz)
        W = regressor(robot, q, dq, ddq)[:, base.independent]
        return float(np.log(np.linalg.cond(W)))

    def inequalities(x, at=t):  # >= 0
        q, dq, ddq = fourier(at, q0, *unpack(x), base_hz)
        out = [(q - lo).ravel(), (hi - q).ravel(), (1.0 - np.abs(dq) / v_max).ravel()]
        if t_max is not None:
            tau = inverse_dynamics(robot, q, dq, ddq)
            out.append((1.0 - np.abs(tau) / t_max).ravel())
        return np.concatenate(out)

    def equalities(x):  # at rest, no acceleration, at t = 0 (and after whole periods)
        a, b = unpack(x)
        return np.concatenate((a.sum(axis=1), (b * ls).sum(axis=1)))

    rng = np.random.default_rng(seed)
    # a feasible start: small coefficients, made to satisfy the equalities
    scale = 0.2 * v_max[:, None] / L
    a0, b0 = rng.uniform(-1, 1, (n, L)) * scale, rng.uniform(-1, 1, (n, L)) * scale
    a0 -= a0.mean(axis=1, keepdims=True)
    b0[:, 0] -= (b0 * ls).sum(axis=1)
    x0 = np.concatenate((a0.ravel(), b0.ravel()))
    with np.errstate(all="ignore"):
        res = minimize(objective, x0, method="SLSQP",
                       constraints=[{"type": "ineq", "fun": inequalities},
                                    {"type": "eq", "fun": equalities}],
                       options={"maxiter": count(max_iterations, "max_iterations"),
                                "ftol": 1e-6})
    x = res.x
    if not np.all(np.abs(equalities(x)) <= 1e-8):
        x = x0  # SLSQP left the equalities: keep the feasible start, say so by its cond
    # the constraints held at the optimiser's instants; between them the motion may pass a
    # bound by a little: shrink the amplitude (q - q0, dq, ddq scale with it) until every
    # bound holds on an instant grid 20 times as fine
    fine = np.arange(20 * N) / (20 * N * base_hz)
    for _ in range(60):
        if np.all(inequalities(x, fine) >= 0.0):
            break
        x = 0.98 * x
    a, b = unpack(x)
    duration = periods / base_hz
    return FourierTrajectory(tuple(q0), tuple(q0), duration, name="exciting", a=a, b=b,
                             base_hz=base_hz, periods=periods,
                             condition=float(np.exp(objective(x))))


__all__ = ["FourierTrajectory", "exciting_trajectory", "fourier"]
