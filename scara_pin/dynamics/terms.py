"""Rigid-body dynamics of any loaded robot: M, C, G, RNEA, ABA and derivatives.

The equation of motion (thesis Eq. 3.13 / 4.1, without friction) is

    M(q) ddq + C(q, dq) dq + G(q) = tau.

Every function takes either one state, ``q : (n,)``, or a batch, ``q : (N, n)``
(time- or sample-first), and returns the matching single or stacked result.
Units: q in [rad] or [m] per joint kind, dq in [rad/s, m/s], tau in [N m, N].
All results are fresh arrays (Pinocchio 4's ``crba``, ``rnea``, ``aba`` ... return
copies; ``computeABADerivatives`` returns views, which :func:`aba_derivatives`
copies; a test guards both).

``check=False`` (M, C and G) skips the shape and finite check of a single state,
for inner loops that already hold valid float64 vectors: then the call costs what
Pinocchio's does.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..core.errors import ScaraPinError
from ..core.validation import FLOAT64, as_state, same_batch
from ..model.actuators import ROLE_ORDER
from ..model.robot import Robot, as_robot

_ndarray = np.ndarray
_isfinite = math.isfinite
_crba, _coriolis, _gravity = pin.crba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity


def _states(robot: Robot, **arrays) -> list[np.ndarray]:
    n = as_robot(robot).nq
    out = [as_state(v, n, k) for k, v in arrays.items()]
    names = list(arrays)
    for name, a in zip(names[1:], out[1:], strict=True):
        same_batch(names[0], out[0], name, a)
    return out


def _stack(fn, arrays: list[np.ndarray], shape: tuple[int, ...]) -> np.ndarray:
    """Apply ``fn`` row by row to a batch and stack the results (time-first)."""
    out = np.empty((arrays[0].shape[0], *shape))
    for i, row in enumerate(zip(*arrays, strict=True)):
        out[i] = fn(*row)
    return out


def mass_matrix(robot: Robot, q, *, check: bool = True) -> np.ndarray:
    """Joint-space inertia matrix M(q) by CRBA.

    robot : Robot from :func:`~scara_pin.model.robot.load_robot`
    q : (n,) or (N, n) -> M : (n, n) or (N, n, n) [kg, kg m, kg m^2]
    check : False skips the input check of a single state (inner loops)
    """
    if not check:
        return _crba(robot.model, robot.data, q)
    # fast path, checks inlined (a call costs 0.06 us): finite float64 vector of the right shape
    if (type(q) is _ndarray and type(robot) is Robot and q.shape == robot.vector_shape
            and q.dtype is FLOAT64 and _isfinite(sum(q.tolist()))):
        return _crba(robot.model, robot.data, q)
    (q,) = _states(robot, q=q)
    m, d = robot.model, robot.data
    if q.ndim == 1:
        return pin.crba(m, d, q)
    return _stack(lambda qi: pin.crba(m, d, qi), [q], (robot.nv, robot.nv))


def coriolis_matrix(robot: Robot, q, dq, *, check: bool = True) -> np.ndarray:
    """Coriolis/centrifugal matrix C(q, dq) (Pinocchio's, with dM/dt - 2C skew).

    robot : Robot from :func:`~scara_pin.model.robot.load_robot`
    q, dq : (n,) or (N, n) -> C : (n, n) or (N, n, n) [kg m^2/s and mixed]
    check : False skips the input check of a single state (inner loops)
    """
    if not check:
        return _coriolis(robot.model, robot.data, q, dq)
    shape = as_robot(robot).vector_shape
    if (type(q) is _ndarray and type(dq) is _ndarray and q.shape == shape and dq.shape == shape
            and q.dtype is FLOAT64 and dq.dtype is FLOAT64
            and _isfinite(sum(q.tolist()) + sum(dq.tolist()))):
        return _coriolis(robot.model, robot.data, q, dq)
    q, dq = _states(robot, q=q, dq=dq)
    m, d = robot.model, robot.data
    if q.ndim == 1:
        return pin.computeCoriolisMatrix(m, d, q, dq)
    return _stack(lambda a, b: pin.computeCoriolisMatrix(m, d, a, b), [q, dq],
                  (robot.nv, robot.nv))


def gravity(robot: Robot, q, *, check: bool = True) -> np.ndarray:
    """Generalised gravity G(q) = rnea(q, 0, 0).

    robot : Robot from :func:`~scara_pin.model.robot.load_robot`
    q : (n,) or (N, n) -> G : (n,) or (N, n) [N m, N]
    check : False skips the input check of a single state (inner loops)
    """
    if not check:
        return _gravity(robot.model, robot.data, q)
    if (type(q) is _ndarray and type(robot) is Robot and q.shape == robot.vector_shape
            and q.dtype is FLOAT64 and _isfinite(sum(q.tolist()))):
        return _gravity(robot.model, robot.data, q)
    (q,) = _states(robot, q=q)
    m, d = robot.model, robot.data
    if q.ndim == 1:
        return pin.computeGeneralizedGravity(m, d, q)
    return _stack(lambda a: pin.computeGeneralizedGravity(m, d, a), [q], (robot.nv,))


def check_actuators_hold(robot: Robot, q) -> None:
    """Refuse, in one line, a robot whose actuators cannot hold it against gravity at rest
    at any configuration of ``q`` ((n,) or (N, n)): |G_j(q)| above joint j's peak torque
    (:attr:`~scara_pin.model.actuators.Actuator.torque_limit`), naming the joint, the
    torque needed and the limit. A robot without actuators (ideal sources) passes."""
    if not robot.actuators:
        return
    G = np.atleast_2d(gravity(robot, q))
    limit = np.array([a.torque_limit for a in robot.actuators])
    need = np.abs(G).max(axis=0)
    for j in np.flatnonzero(need > limit):
        unit = "N" if robot.joint_units[j] == "m" else "N m"
        payload = f" with {robot.params.payload:g} kg of payload" if robot.params else ""
        role = ROLE_ORDER.get(robot.name, robot.joint_names)[j]
        raise ScaraPinError(
            f"the actuators ({robot.actuator_set}) cannot hold {robot.name}{payload} at "
            f"rest: joint {j + 1} (the {role}) needs {need[j]:.4g} {unit} "
            f"against gravity, its actuator gives at most {limit[j]:.4g} {unit}; take a "
            "larger actuator set or a lighter payload")


def nonlinear_effects(robot: Robot, q, dq) -> np.ndarray:
    """C(q, dq) dq + G(q) = rnea(q, dq, 0).

    robot : Robot from :func:`~scara_pin.model.robot.load_robot`
    q, dq : (n,) or (N, n) -> h : (n,) or (N, n) [N m, N]
    """
    q, dq = _states(robot, q=q, dq=dq)
    m, d = robot.model, robot.data
    if q.ndim == 1:
        return pin.nonLinearEffects(m, d, q, dq)
    return _stack(lambda a, b: pin.nonLinearEffects(m, d, a, b), [q, dq], (robot.nv,))


def inverse_dynamics(robot: Robot, q, dq, ddq) -> np.ndarray:
    """tau = M ddq + C dq + G by RNEA.

    robot : Robot from :func:`~scara_pin.model.robot.load_robot`
    q, dq, ddq : (n,) or (N, n) -> tau : (n,) or (N, n) [N m, N]
    """
    q, dq, ddq = _states(robot, q=q, dq=dq, ddq=ddq)
    m, d = robot.model, robot.data
    if q.ndim == 1:
        return pin.rnea(m, d, q, dq, ddq)
    return _stack(lambda a, b, c: pin.rnea(m, d, a, b, c), [q, dq, ddq], (robot.nv,))


def forward_dynamics(robot: Robot, q, dq, tau) -> np.ndarray:
    """ddq = M^-1 (tau - C dq - G) by ABA.

    robot : Robot from :func:`~scara_pin.model.robot.load_robot`
    q, dq, tau : (n,) or (N, n) -> ddq : (n,) or (N, n) [rad/s^2, m/s^2]
    """
    q, dq, tau = _states(robot, q=q, dq=dq, tau=tau)
    m, d = robot.model, robot.data
    if q.ndim == 1:
        return pin.aba(m, d, q, dq, tau)
    return _stack(lambda a, b, c: pin.aba(m, d, a, b, c), [q, dq, tau], (robot.nv,))


def aba_derivatives(robot: Robot, q, dq, tau) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Partial derivatives of ABA: (d ddq/dq, d ddq/d dq, M^-1), each (n, n).

    From Pinocchio's ``computeABADerivatives`` (Carpentier & Mansard, RSS 2018), which
    returns views into ``robot.data``; these are copies, so the next call leaves them
    alone. Pinocchio 4.1 fills M^-1 whole (symmetric). Single state only.
    robot : Robot from :func:`~scara_pin.model.robot.load_robot`
    q, dq, tau : (n,) state and joint torques [rad or m, rad/s or m/s, N m or N]
    """
    q, dq, tau = _states(robot, q=q, dq=dq, tau=tau)
    if q.ndim != 1:
        raise ScaraPinError("aba_derivatives takes one state (n,), not a batch")
    ddq_dq, ddq_dv, minv = pin.computeABADerivatives(robot.model, robot.data, q, dq, tau)
    return ddq_dq.copy(), ddq_dv.copy(), minv.copy()


def mcg(robot: Robot, q, dq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C and G together, for one state or a batch (workspace scans).

    robot : Robot from :func:`~scara_pin.model.robot.load_robot`
    q, dq : (N, n) -> M : (N, n, n), C : (N, n, n), G : (N, n)
    """
    q, dq = _states(robot, q=q, dq=dq)
    m, d = robot.model, robot.data
    if q.ndim == 1:
        return (pin.crba(m, d, q), pin.computeCoriolisMatrix(m, d, q, dq),
                pin.computeGeneralizedGravity(m, d, q))
    n_samples, n = q.shape
    M = np.empty((n_samples, n, n))
    C = np.empty((n_samples, n, n))
    G = np.empty((n_samples, n))
    crba, cor, grav = pin.crba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity
    for i in range(n_samples):
        qi = q[i]
        M[i] = crba(m, d, qi)
        C[i] = cor(m, d, qi, dq[i])
        G[i] = grav(m, d, qi)
    return M, C, G
