"""The one simulation engine: fixed-step ROS2 and RK4 over the compiled kernels.

A step is two Pinocchio calls from Python (``computeABADerivatives`` and ``aba``
for ROS2, four ``aba`` for RK4), which write into Pinocchio's own ``Data``
buffers, and compiled kernels (:mod:`scara_pin.sim.kernels`) for everything else. No
array is allocated per step. The same loop serves continuous control, sensor
noise (drawn up front from the seeded generator, one draw per step) and
sampled-data control (zero-order hold; the plant is integrated by ROS2 between
control instants with the plant-only Jacobian, and tau_hat[k+1] = tau_hat[k] +
Tc sigma s[k], as a digital controller would).

Any plant works: a :class:`~scara_pin.plant.PinocchioPlant` runs on its ``Data``
buffers directly; any other object with ``aba`` and ``aba_derivatives`` (e.g. the
published closed-form model) has its results copied into buffers.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..controllers import Controller
from ..friction import Friction
from ..params import ScaraPinError
from . import kernels as K
from .integrators import GAMMA, DivergenceError

#: A state component whose magnitude exceeds this is taken as divergence.
DIVERGENCE_LIMIT = 1e8


@functools.cache
def packed_kernels():
    """The packed ROS2 kernels of the plain loop, called without type dispatch (their
    arguments are always S float64, P int64, k int); compiled or loaded on first use."""
    return K.compiled(K.ros2_stage_packed), K.compiled(K.ros2_finish_packed)


def state_names(n: int) -> list[str]:
    """Names of the 3n state components, for error messages."""
    return [f"{k}[{j + 1}]" for k in ("q", "dq", "tau_hat") for j in range(n)]


class _PinocchioBuffers:
    """Pinocchio's own Data buffers as flat views (row-major, stable memory)."""

    def __init__(self, plant) -> None:
        model, data = plant.model, plant.data
        n = model.nv
        z = np.zeros(n)
        pin.computeABADerivatives(model, data, z, z, z)
        self.A = data.ddq_dq.reshape(-1)
        self.B = data.ddq_dv.reshape(-1)
        self.Mi = data.Minv.reshape(-1)
        self.ddq = data.ddq
        if not all(np.shares_memory(a, b) for a, b in ((self.A, data.ddq_dq),
                                                        (self.Mi, data.Minv))):
            raise ScaraPinError("Pinocchio's Data buffers are not row-major views")
        # bound methods without a Python frame per call: functools.partial is C
        self.derivatives = functools.partial(pin.computeABADerivatives, model, data)
        self.aba = functools.partial(pin.aba, model, data)


class _CopiedBuffers:
    """Buffers filled from a plant object's ``aba_derivatives`` and ``aba``."""

    def __init__(self, plant, n: int) -> None:
        self.A, self.B, self.Mi, self.ddq = (np.zeros(n * n), np.zeros(n * n),
                                             np.zeros(n * n), np.zeros(n))

        def derivatives(q, v, tau):
            ddq, A, B, Mi = plant.aba_derivatives(q, v, tau)
            self.A[:], self.B[:], self.Mi[:] = (np.ravel(A), np.ravel(B), np.ravel(Mi))
            self.ddq[:] = ddq

        def aba(q, v, tau):
            self.ddq[:] = plant.aba(q, v, tau)

        self.derivatives, self.aba = derivatives, aba


@dataclass(frozen=True)
class Integration:
    """What :meth:`Engine.run` returns: stored times (N,) [s] and states (N, 3n), the
    held torques of sampled-data control (N, n) or None, and the steps taken."""

    t: np.ndarray
    Y: np.ndarray
    u_held: np.ndarray | None
    steps: int


class Engine:
    """The closed loop of one robot, controller, friction model and reference table.

    ``table`` is a :class:`~scara_pin.sim.loop.ReferenceTable`-like object with
    ``right``/``left`` = (qd, dqd, d qd/dt, d dqd/dt), each (n_t, n), at spacing ``h``.
    """

    def __init__(self, plant, controller: Controller, friction: Friction, table, *,
                 n: int, rates: bool) -> None:
        self.n = n
        self.controller = controller
        self.friction = friction
        self.table = table
        pinocchio = getattr(plant, "name", "") == "pinocchio" and hasattr(plant, "data")
        self.buffers = _PinocchioBuffers(plant) if pinocchio else _CopiedBuffers(plant, n)
        self.S = np.zeros(K.workspace_size(n))
        self.views = {k: self.S[sl] for k, sl in K.layout(n).items()}
        self._fill_parameters(rates)
        self.model_term = _ModelTerm(controller, self.views) if controller.model_based else None
        nt = table.right[0].shape[0]
        self.X_table = np.empty(1 + 2 * nt * 4 * n)  # [nt, then (side, i, signal, joint)]
        self.X_table[0] = nt
        view = self.X_table[1:].reshape(2, nt, 4, n)
        for side, signals in enumerate((table.right, table.left)):
            for signal, values in enumerate(signals):
                view[side, :, signal, :] = values

    def _fill_parameters(self, rates: bool) -> None:
        S, v, n = self.S, self.views, self.n
        ctrl, g = self.controller, self.controller.gains
        S[K.N] = n
        S[K.SMC] = ctrl.kind in ("pd-smc", "apd-smc")
        S[K.ADAPT] = ctrl.adaptive
        S[K.RATES] = rates
        S[K.INV_PHI] = 1.0 / g.phi
        S[K.SIGMA] = g.sigma
        v["kp"][:], v["kd"][:], v["ks"][:], v["lam"][:] = g.kp, g.kd, g.ks, g.lam
        v["ks_lam_phi"][:] = g.ks * g.lam / g.phi
        v["ks_phi"][:] = g.ks / g.phi
        S[K.HAS_LIMIT] = ctrl.torque_limit is not None
        v["lim"][:] = np.inf if ctrl.torque_limit is None else ctrl.torque_limit
        S[K.MODEL] = {"pd-gravity": 1.0, "computed-torque": 2.0}.get(ctrl.kind, 0.0)
        fr, p = self.friction, self.friction.params
        S[K.FRICTION] = fr.model != "none"
        S[K.KC] = p.factor * (-1.0 if fr.model == "published" else 1.0)
        S[K.FC], S[K.FS], S[K.FT], S[K.KB] = p.fc, p.fs, p.ft, p.factor * p.b
        S[K.SMOOTH] = fr.smooth_eps is not None
        S[K.EPS] = fr.smooth_eps or 1.0
        S[K.LIMIT] = DIVERGENCE_LIMIT

    def _inputs(self, noise: np.ndarray | None) -> np.ndarray:
        self.S[K.NOISY] = noise is not None
        self.S[K.NOISE_OFF] = len(self.X_table)
        if noise is None:
            return self.X_table
        return np.concatenate((self.X_table, np.ascontiguousarray(noise, float).ravel()))

    def run(self, y0: np.ndarray, h: float, n_steps: int, *, integrator: str = "ros2",
            substeps: int = 1, store_every: int = 1, noise: np.ndarray | None = None,
            control_every: int | None = None, label: str = "",
            progress: Callable[[float], None] | None = None) -> Integration:
        """Integrate ``n_steps`` steps of ``h`` [s] from ``y0`` (3n).

        Parameters
        ----------
        integrator : "ros2" or "rk4" (each step split into ``substeps``; the table's
            spacing is h/substeps for ROS2 and half that for RK4)
        noise : (steps or control samples, 2, n) measurement noise on q and dq, or None
        control_every : sampled-data control every this many steps (ROS2 only)

        Raises DivergenceError naming the time and the state component.
        """
        n, S, b = self.n, self.S, self.buffers
        ny = 3 * n
        per_step = substeps * (2 if integrator == "rk4" else 1)
        need = n_steps * per_step + 2
        if int(self.X_table[0]) < need:
            raise ScaraPinError(f"the reference table has {int(self.X_table[0])} samples; "
                                f"{n_steps} steps need {need}")
        if noise is not None:
            draws = -(-n_steps // control_every) if control_every else n_steps * substeps
            if noise.shape != (draws, 2, n):
                raise ScaraPinError(f"noise must have shape ({draws}, 2, {n}), "
                                    f"got {noise.shape}")
        X = self._inputs(noise)
        n_out = n_steps // store_every + 1
        Y = np.empty(n_out * ny)
        y, y1 = self.views["y"], self.views["y1"]
        y[:] = y0
        Y[:ny] = y
        q, v, q1, v1 = y[:n], y[n:2 * n], y1[:n], y1[n:2 * n]
        tau, tau2 = self.views["tau"], self.views["tau2"]
        hs = h / substeps
        S[K.H], S[K.C] = hs, GAMMA * hs
        S[K.HELD] = 0.0
        report = max(1, n_steps // 50)
        A, B, Mi, ddq = b.A, b.B, b.Mi, b.ddq
        deriv, aba = b.derivatives, b.aba
        u_log = None
        bad = -1
        k = 0
        mt = self.model_term
        if mt is not None and control_every is None:
            bad, k = self._run_model_based(mt, X, Y, h, n_steps, integrator, substeps,
                                           store_every, progress, report)
        elif control_every is not None:
            if integrator != "ros2" or substeps != 1:
                raise ScaraPinError("sampled-data control runs with integrator 'ros2'")
            n_samples = -(-n_steps // control_every)
            u_log = np.empty(n_samples * n)
            Tc = control_every * h
            stage, finish, begin = K.ros2_stage, K.ros2_finish, K.begin_step
            sample = K.control_sample
            for k in range(n_steps):
                if k % control_every == 0:
                    if mt is not None:  # the model term at the measured state
                        K.model_input(S, X, 0, 0, k, k // control_every)
                        mt.value()
                    sample(S, X, k, k // control_every, Tc, u_log, k // control_every)
                begin(S, X, k, 0)
                deriv(q, v, tau)
                if not stage(S, X, A, B, Mi, ddq, k, 0):
                    raise ScaraPinError(f"ROS2 iteration matrix is singular at t = {k * h:.6g} s")
                aba(q1, v1, tau2)
                row = (k + 1) // store_every if (k + 1) % store_every == 0 else -1
                bad = finish(S, X, Mi, ddq, Y, k, 0, row, -1, 0)
                if bad >= 0:
                    break
                if progress is not None and (k + 1) % report == 0:
                    progress((k + 1) / n_steps)
        elif integrator == "ros2":
            if substeps != 1:
                raise ScaraPinError("ROS2 takes one step per dt (substeps are for RK4)")
            stage, finish = packed_kernels()
            # X, A, B, Mi, ddq and Y stay referenced (and unmoved) while P is used
            P = K.pointer_table(store_every, {"X": X, "A": A, "B": B, "Mi": Mi,
                                              "ddq": ddq, "Y": Y})
            K.begin_step(S, X, 0, 0)
            for start in range(0, n_steps, report):
                for k in range(start, min(start + report, n_steps)):
                    deriv(q, v, tau)
                    if not stage(S, P, k):
                        raise ScaraPinError("ROS2 iteration matrix is singular at "
                                            f"t = {k * h:.6g} s")
                    aba(q1, v1, tau2)
                    bad = finish(S, P, k)
                    if bad >= 0:
                        break
                if bad >= 0:
                    break
                if progress is not None:
                    progress((k + 1) / n_steps)
        elif integrator == "rk4":
            rstage, begin, check = K.rk4_stage, K.rk4_begin, K.check_store
            for k in range(n_steps):
                for j in range(substeps):
                    m = k * substeps + j
                    begin(S, X, 2 * m, m)
                    aba(q, v, tau)
                    rstage(S, X, ddq, 0, 2 * m, m, Y, -1)
                    aba(q1, v1, tau)
                    rstage(S, X, ddq, 1, 2 * m, m, Y, -1)
                    aba(q1, v1, tau)
                    rstage(S, X, ddq, 2, 2 * m, m, Y, -1)
                    aba(q1, v1, tau)
                    rstage(S, X, ddq, 3, 2 * m, m, Y, -1)
                row = (k + 1) // store_every if (k + 1) % store_every == 0 else -1
                bad = check(S, Y, row)
                if bad >= 0:
                    break
                if progress is not None and (k + 1) % report == 0:
                    progress((k + 1) / n_steps)
        else:
            raise ScaraPinError(f"unknown integrator {integrator!r}: expected ros2 or rk4")
        if bad >= 0:
            raise DivergenceError(
                f"integration diverged at t = {(k + 1) * h:.6g} s: {state_names(n)[bad]} = "
                f"{y[bad]:.3g} ({label or integrator}, step {h:.3g} s); "
                + _advice(integrator, control_every))
        T = (np.arange(n_out) * store_every) * h  # as k h, bit for bit
        held = None if u_log is None else u_log.reshape(-1, n)
        return Integration(T, Y.reshape(n_out, ny), held, n_steps)


    def _run_model_based(self, mt, X, Y, h, n_steps, integrator, substeps, store_every,
                         progress, report):
        """The loop of pd-gravity and computed torque: a third Pinocchio call per stage
        (``computeRNEADerivatives`` at stage 1 of ROS2, ``rnea`` otherwise) gives the
        model term, copied into S, before the stage's torque."""
        S, b, n = self.S, self.buffers, self.n
        v = self.views
        q, dq, q1, v1 = v["y"][:n], v["y"][n:2 * n], v["y1"][:n], v["y1"][n:2 * n]
        tau, tau2 = v["tau"], v["tau2"]
        A, B, Mi, ddq = b.A, b.B, b.Mi, b.ddq
        deriv, aba = b.derivatives, b.aba
        inp, torque = K.model_input, K.stage_torque
        bad, k = -1, 0
        if integrator == "ros2":
            for k in range(n_steps):
                inp(S, X, 0, 0, k, k)
                mt.partials()
                torque(S, X, 0, 0, k, k, 0, True)
                deriv(q, dq, tau)
                if not K.ros2_stage(S, X, A, B, Mi, ddq, k, k):
                    raise ScaraPinError(f"ROS2 iteration matrix is singular at t = {k * h:.6g} s")
                inp(S, X, 1, 1, k + 1, k)
                mt.value()
                torque(S, X, 1, 1, k + 1, k, 1, False)
                aba(q1, v1, tau2)
                row = (k + 1) // store_every if (k + 1) % store_every == 0 else -1
                bad = K.ros2_finish(S, X, Mi, ddq, Y, k, k, row, -1, 0)
                if bad >= 0:
                    break
                if progress is not None and (k + 1) % report == 0:
                    progress((k + 1) / n_steps)
            return bad, k
        for k in range(n_steps):
            for j in range(substeps):
                m = k * substeps + j
                i = 2 * m
                for stage, (sel, side, iref) in enumerate(((0, 0, i), (1, 0, i + 1),
                                                           (1, 0, i + 1), (1, 1, i + 2))):
                    inp(S, X, sel, side, iref, m)
                    mt.value()
                    torque(S, X, sel, side, iref, m, 0, False)
                    aba(q if sel == 0 else q1, dq if sel == 0 else v1, tau)
                    K.rk4_stage(S, X, ddq, stage, i, m, Y, -1)
            row = (k + 1) // store_every if (k + 1) % store_every == 0 else -1
            bad = K.check_store(S, Y, row)
            if bad >= 0:
                break
            if progress is not None and (k + 1) % report == 0:
                progress((k + 1) / n_steps)
        return bad, k


class _ModelTerm:
    """The nominal model's term of a model-based controller, by Pinocchio, into S."""

    def __init__(self, controller: Controller, views: dict) -> None:
        model = controller.model
        self.model, self.data = model, model.createData()
        self.qm, self.vm, self.am = views["qm"], views["vm"], views["am"]
        self.tm, self.dtq, self.dtv, self.cm = (views["tm"], views["dtq"], views["dtv"],
                                                views["cm"])
        self._rnea = functools.partial(pin.rnea, model, self.data)
        self._rnead = functools.partial(pin.computeRNEADerivatives, model, self.data)

    def value(self) -> None:
        self.tm[:] = self._rnea(self.qm, self.vm, self.am)

    def partials(self) -> None:
        dq, dv, M = self._rnead(self.qm, self.vm, self.am)
        self.tm[:] = self.data.tau
        self.dtq[:] = dq.reshape(-1)
        self.dtv[:] = dv.reshape(-1)
        self.cm[:] = np.asarray(M).reshape(-1)  # symmetric, so either order


def _advice(integrator: str, control_every: int | None) -> str:
    if control_every is not None:
        return ("the controller rate is too low for these gains: raise the rate or lower "
                "the gains (a zero-order hold destabilises stiff loops)")
    if integrator == "ros2":
        return "check the plant, the gains and the friction model, or try a smaller step"
    return "use a smaller step or the implicit 'ros2' scheme"


__all__ = ["DIVERGENCE_LIMIT", "Engine", "Integration", "state_names"]
