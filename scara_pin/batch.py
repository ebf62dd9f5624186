"""Lockstep batches: K compatible runs integrated together, one vectorised ROS2 step.

Runs that share the controller kind, phi, sigma, the friction model, the step and
the horizon (they may differ in robot parameters, payload, friction magnitudes,
gains Kp/Kd/Ks/lambda, trajectory and robot topology) advance together: the
controller and friction laws act on (K, 4) arrays (``Controller.stacked``,
``Friction.stacked``), Pinocchio evaluates ABA and its derivatives per run, and
the K iteration matrices W = I - gamma h J are inverted in one batched call.
The arithmetic is that of :meth:`ClosedLoop.ros2_step`, run for run (tested to
round-off). A run that diverges is stopped and reported; the others go on.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .closed_loop import STATE_NAMES
from .controllers import Controller
from .experiments import RunSpec, simulate_arguments
from .friction import Friction
from .integrators import GAMMA, DivergenceError
from .plant import PinocchioPlant
from .result import SimulationResult
from .simulate import _result, _setup
from .trajectory import SingularPathWarning

_SETUP_KEYS = ("conventions", "preset", "params", "payload", "gains", "torque_limit",
               "friction", "friction_params", "reference", "integrator", "dt",
               "rk4_max_substeps", "plant", "elbow", "t_end", "warn")


def batchable(spec: RunSpec) -> bool:
    """Can ``spec`` run in a lockstep batch (ROS2, continuous control, Pinocchio plant,
    no sensor noise)?"""
    return (spec.plant == "pinocchio" and spec.control_rate is None and spec.noise_q == 0
            and spec.noise_dq == 0)


def batch_key(spec: RunSpec) -> tuple:
    """Runs with equal keys can share a batch."""
    scales = dict(spec.gain_scale)
    return (spec.controller, spec.conventions, spec.dt, spec.t_end, spec.friction,
            spec.smooth_eps, spec.torque_limit, scales.get("phi", 1.0),
            scales.get("sigma", 1.0))


def simulate_batch(specs: Sequence[RunSpec]) -> list[SimulationResult | DivergenceError]:
    """Run compatible ``specs`` in lockstep; a diverged run yields its DivergenceError."""
    setups = []
    for spec in specs:
        if not batchable(spec):
            raise ValueError(f"{spec.label()} cannot run in a lockstep batch")
        args, kwargs = simulate_arguments(spec)
        opts = {k: None for k in _SETUP_KEYS}
        opts.update(preset="thesis", integrator="ros2", rk4_max_substeps=1, elbow=1,
                    warn=False)
        opts.update({k: v for k, v in kwargs.items() if k in _SETUP_KEYS})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SingularPathWarning)
            setups.append(_setup(*args, **opts))
    first = setups[0]
    for su in setups[1:]:
        if (su.dt, su.n_steps, su.store_every, su.ctrl.adaptive) != \
                (first.dt, first.n_steps, first.store_every, first.ctrl.adaptive):
            raise ValueError("runs of a lockstep batch need the same step, horizon and "
                             "controller kind")
    t0 = time.perf_counter()
    T, Y, errors = _integrate(setups)
    wall = (time.perf_counter() - t0) / len(setups)
    out: list = []
    extra = {"control_rate": None, "noise_q": [0.0] * 4, "noise_dq": [0.0] * 4, "seed": 0,
             "lockstep_batch": len(setups)}
    for k, su in enumerate(setups):
        if errors[k] is not None:
            out.append(errors[k])
        else:
            out.append(_result(su, T, Y[:, k], wall, dt_run=su.dt, extra=extra))
    return out


def _integrate(setups, limit: float = 1e8):
    K = len(setups)
    first = setups[0]
    adaptive = first.ctrl.adaptive
    n, ny = 4, first.y0.size
    h, n_steps, every = first.dt, first.n_steps, first.store_every
    c = GAMMA * h
    ctrl = Controller.stacked([s.ctrl for s in setups])
    fric = Friction.stacked([s.fric for s in setups])
    plants: list[PinocchioPlant] = [s.plant for s in setups]
    # reference tables, time-first and run-second: (n_t, K, 4)
    right = [np.stack([s.loop.reference.right[j] for s in setups], axis=1) for j in range(4)]
    left = [np.stack([s.loop.reference.left[j] for s in setups], axis=1) for j in range(4)]
    models = [(p.model, p.data) for p in plants]
    eye = np.eye(n)
    il = np.tril_indices(n, -1)
    A, B, minv = (np.empty((K, n, n)) for _ in range(3))
    ddq, ddq2 = np.empty((K, n)), np.empty((K, n))
    if adaptive:
        g = ctrl.gains
        csl, csig = c * g.sigma * g.lam, c * g.sigma  # (K, 4), scalar
    Y = np.stack([s.y0 for s in setups])
    out = np.empty((n_steps // every + 1, K, ny))
    out[0] = Y
    alive = np.ones(K, dtype=bool)
    errors: list = [None] * K
    for step in range(n_steps):
        t = step * h
        i, i2 = step, step + 1  # table rows of t and t + h (the table step is h)
        q, v = Y[:, :n], Y[:, n:2 * n]
        th = Y[:, 2 * n:] if adaptive else None
        qd, dqd, rq, rv = (x[i] for x in right)
        e, de = qd - q, dqd - v
        u, du_e, du_de, du_th = ctrl.torque_and_partials(e, de, th)
        f, df = fric.torque_and_derivative(v)
        tau = u - f
        for k, (m, d) in enumerate(models):
            A[k], B[k], minv[k] = pin.computeABADerivatives(m, d, q[k], v[k], tau[k])
            ddq[k] = d.ddq
        minv[:, il[0], il[1]] = minv[:, il[1], il[0]]  # Pinocchio fills the upper triangle
        Aq = A - minv * du_e[:, None, :]
        Av = B - minv * (du_de + df)[:, None, :]
        ft_v = (minv @ (du_e * rq + du_de * rv)[..., None])[..., 0]
        cAq = c * Aq
        # W k = r reduces to S k_v = r_v + c Aq r_q (+ c Ath (r_t - c sigma lambda r_q)),
        # S = I - c Av - c^2 Aq (+ c Ath diag(c^2 sigma lambda + c sigma)); see ros2_step
        S = eye - c * Av - c * cAq
        if adaptive:
            cAth = c * (minv * np.broadcast_to(du_th, e.shape)[:, None, :])
            S += cAth * (c * csl + csig)[:, None, :]
            r1 = (v, ddq + c * ft_v, ctrl.adaptation(e, de) + c * ctrl.adaptation(rq, rv))
        else:
            r1 = (v, ddq + c * ft_v, None)
        Sinv = np.linalg.inv(S)

        mats = (cAq, cAth if adaptive else None, Sinv, c, csl if adaptive else None,
                csig if adaptive else None)
        k1 = _solve(*r1, *mats)
        Y2 = Y + h * k1
        q2, v2 = Y2[:, :n], Y2[:, n:2 * n]
        th2 = Y2[:, 2 * n:] if adaptive else None
        qd2, dqd2, _, _ = (x[i2] for x in left)
        e2, de2 = qd2 - q2, dqd2 - v2
        tau2 = ctrl.torque(e2, de2, th2) - fric.torque(v2)
        for k, (m, d) in enumerate(models):
            ddq2[k] = pin.aba(m, d, q2[k], v2[k], tau2[k])
        g2 = v2 - 2.0 * k1[:, :n]
        g2v = ddq2 - 2.0 * k1[:, n:2 * n] - c * ft_v
        if adaptive:
            g2t = (ctrl.adaptation(e2, de2) - 2.0 * k1[:, 2 * n:]
                   - c * ctrl.adaptation(rq, rv))
            k2 = _solve(g2, g2v, g2t, *mats)
        else:
            k2 = _solve(g2, g2v, None, *mats)
        Ynew = Y + h * (1.5 * k1 + 0.5 * k2)
        bad = ~np.all(np.isfinite(Ynew) & (np.abs(Ynew) <= limit), axis=1) & alive
        for k in np.flatnonzero(bad):
            j = int(np.argmax(~np.isfinite(Ynew[k]) | (np.abs(Ynew[k]) > limit)))
            errors[k] = DivergenceError(
                f"integration diverged at t = {t + h:.6g} s: {STATE_NAMES[j]} = "
                f"{Ynew[k, j]:.3g} (ros2 lockstep batch, step {h:.3g} s); check the plant, "
                "the gains and the friction model, or try a smaller step")
            alive[k] = False
        Ynew[~alive] = Y[~alive]  # a stopped run stays frozen (its result is the error)
        Y = Ynew
        if (step + 1) % every == 0:
            out[(step + 1) // every] = Y
    T = np.arange(n_steps // every + 1) * (h * every)
    return T, out, errors


def _solve(rq, rv, rt, cAq, cAth, Sinv, c, csl, csig):
    """k = W^-1 r for a batch, by the reduced 4x4 system (see ClosedLoop.ros2_step)."""
    rhs = rv + (cAq @ rq[..., None])[..., 0]
    if rt is not None:
        rhs += (cAth @ (rt - csl * rq)[..., None])[..., 0]
    kv = (Sinv @ rhs[..., None])[..., 0]
    kq = rq + c * kv
    if rt is None:
        return np.concatenate((kq, kv), axis=1)
    return np.concatenate((kq, kv, rt - csl * kq - csig * kv), axis=1)


def run_batched(specs: Sequence[RunSpec], *, chunk: int = 32) -> list:
    """Run specs, batching the compatible ones in lockstep (chunks of ``chunk``); the
    others run one by one. Results (or DivergenceErrors) in the order of ``specs``."""
    from .experiments import run_spec

    out: list = [None] * len(specs)
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(specs):
        if batchable(s):
            groups.setdefault(batch_key(s), []).append(i)
        else:
            try:
                out[i] = run_spec(s)
            except DivergenceError as exc:
                out[i] = exc
    for idx in groups.values():
        # the same horizon is needed: sub-group by the resolved number of steps
        for start in range(0, len(idx), chunk):
            part = idx[start:start + chunk]
            by_steps: dict = {}
            for i in part:
                by_steps.setdefault(_steps_of(specs[i]), []).append(i)
            for members in by_steps.values():
                for i, r in zip(members, simulate_batch([specs[i] for i in members]),
                                strict=True):
                    out[i] = r
    return out


def plan_chunks(specs: Sequence[RunSpec], workers: int, *, size: int = 24) -> list[list[int]]:
    """Indices of ``specs`` grouped into lockstep chunks (compatible runs, at most
    ``size`` each, split so that ``workers`` processes share every group)."""
    groups: dict = {}
    for i, spec in enumerate(specs):
        key = (batch_key(spec), _steps_of(spec)) if batchable(spec) else ("single", i)
        groups.setdefault(key, []).append(i)
    out = []
    for members in groups.values():
        n = max(1, min(size, math.ceil(len(members) / max(1, workers))))
        out += [members[i:i + n] for i in range(0, len(members), n)]
    return out


def _steps_of(spec: RunSpec) -> tuple:
    from .simulate import DEFAULT_DT
    from .trajectory import get_trajectory

    dt = spec.dt or DEFAULT_DT[spec.conventions]
    T = spec.t_end or get_trajectory(spec.trajectory).duration
    return (math.ceil(T / dt - 1e-9), dt)
