"""The one simulation engine: fixed-step ROS2 and RK4 over the compiled kernels.

A ROS2 step runs wholly in compiled code where the plant has compiled dynamics (its
generated code, :mod:`scara_pin.dynamics.codegen`: Pinocchio's ``computeABADerivatives`` and
``aba`` for this model, checked against them; or the closed-form plant's cfuncs) and a
model-based law's nominal model has them too: those and the kernels
(:mod:`scara_pin.engine.kernels`). Otherwise (a model too large to generate, RK4) a step
makes Pinocchio calls from Python (``computeABADerivatives`` and ``aba`` for ROS2, four
``aba`` for RK4), which write into Pinocchio's own ``Data`` buffers, and the kernels do
the rest. No array is allocated per step. The same loop
serves continuous control, sensor noise (drawn up front from the seeded generator, one
draw per step) and sampled-data control (zero-order hold; the plant is integrated by
ROS2 between control instants with the plant-only Jacobian, and tau_hat[k+1] =
tau_hat[k] + Tc sigma s[k], as a digital controller would).

Any plant works: a :class:`~scara_pin.dynamics.plant.PinocchioPlant` runs on its ``Data``
buffers directly; any other object with ``aba`` and ``aba_derivatives`` (e.g. the
published closed-form model) has its results copied into buffers.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..control.controller import Controller
from ..core.errors import ScaraPinError
from ..dynamics.codegen import compiled_dynamics
from ..dynamics.friction import Friction
from ..dynamics.plant import PinocchioPlant
from . import kernels as K
from .integrators import GAMMA, DivergenceError

#: A state component whose magnitude exceeds this is taken as divergence.
DIVERGENCE_LIMIT = 1e8


@functools.cache
def packed_kernels():
    """The packed ROS2 kernels (stage, finish of the plain loop, and begin and finish of
    the sampled-data loop), called without type dispatch (their arguments are always S
    float64, P int64, k int); compiled or loaded on first use."""
    return tuple(K.compiled(kernel) for kernel in (
        K.ros2_stage_packed, K.ros2_finish_packed, K.sampled_begin_packed,
        K.sampled_finish_packed))


def state_names(n: int) -> list[str]:
    """Names of the 3n state components for error messages, joints numbered from 1 as in
    the study ("dq of joint 4")."""
    return [f"{k} of joint {j + 1}" for k in ("q", "dq", "tau_hat") for j in range(n)]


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
    """Buffers filled from a plant object's ``aba_derivatives`` and ``aba``, or written
    by its ``aba_derivatives_into(q, v, tau, A, B, Mi, ddq)`` and ``aba_into(q, v, tau,
    ddq)`` where it has them (the closed-form plant: one compiled call each)."""

    def __init__(self, plant, n: int) -> None:
        self.A, self.B, self.Mi, self.ddq = (np.zeros(n * n), np.zeros(n * n),
                                             np.zeros(n * n), np.zeros(n))
        if hasattr(plant, "aba_derivatives_into") and hasattr(plant, "aba_into"):
            self.derivatives = functools.partial(_into, plant.aba_derivatives_into, self)
            self.aba = functools.partial(_aba_into, plant.aba_into, self.ddq)
            return

        def derivatives(q, v, tau):
            ddq, A, B, Mi = plant.aba_derivatives(q, v, tau)
            self.A[:], self.B[:], self.Mi[:] = (np.ravel(A), np.ravel(B), np.ravel(Mi))
            self.ddq[:] = ddq

        def aba(q, v, tau):
            self.ddq[:] = plant.aba(q, v, tau)

        self.derivatives, self.aba = derivatives, aba


def _into(fill, buffers, q, v, tau):
    fill(q, v, tau, buffers.A, buffers.B, buffers.Mi, buffers.ddq)


def _aba_into(fill, ddq, q, v, tau):
    fill(q, v, tau, ddq)


@dataclass(frozen=True)
class Integration:
    """What :meth:`Engine.run` returns: stored times (N,) [s] and states (N, 3n), the
    control torque u and friction torque f the kernels computed at each stored sample
    (N, n) [N m, N], the held torques of sampled-data control (samples, n) or None, and
    the steps taken."""

    t: np.ndarray
    Y: np.ndarray
    u: np.ndarray
    f: np.ndarray
    u_held: np.ndarray | None
    steps: int


class Engine:
    """The closed loop of one robot, controller, friction model and reference table.

    ``table`` is a :class:`~scara_pin.engine.reference.ReferenceTable`-like object with
    ``right``/``left`` = (qd, dqd, d qd/dt, d dqd/dt), each (n_t, n), at spacing ``h``
    (and, for :meth:`rhs` and :meth:`jacobian` at any t, ``table(t, side)``).
    """

    def __init__(self, plant, controller: Controller, friction: Friction, table, *,
                 n: int, rates: bool) -> None:
        self.n = n
        self.controller = controller
        self.friction = friction
        self.table = table
        self.buffers = _PinocchioBuffers(plant) if isinstance(plant, PinocchioPlant) \
            else _CopiedBuffers(plant, n)
        #: the plant's compiled dynamics (scara_pin.dynamics.codegen, or the closed-form plant's
        #: cfuncs), which the ROS2 loops call from compiled code; None: the plant's
        #: calls from Python
        self.compiled = getattr(plant, "compiled", None)
        G = controller.parameters()
        self.S = np.zeros(K.workspace_size(n, G.size))
        self.views = {k: self.S[sl] for k, sl in K.layout(n, G.size).items()}
        self._fill_parameters(G, rates)
        self.model_term = _ModelTerm(controller, self.views) if controller.model_based else None
        nt = table.right[0].shape[0]
        self.X_table = np.empty(1 + 2 * nt * 4 * n)  # [nt, then (side, i, signal, joint)]
        self.X_table[0] = nt
        view = self.X_table[1:].reshape(2, nt, 4, n)
        for side, signals in enumerate((table.right, table.left)):
            for signal, values in enumerate(signals):
                view[side, :, signal, :] = values
        self._X_point = np.zeros(1 + 2 * 4 * n)
        self._X_point[0] = 1

    def _fill_parameters(self, G: np.ndarray, rates: bool) -> None:
        S, v, n = self.S, self.views, self.n
        ctrl, law = self.controller, self.controller.law
        S[K.N] = n
        S[K.STATEFUL] = law.stateful
        S[K.RATES] = rates
        S[K.MODEL] = law.model_code
        # a user-space address (< 2^47) is exact in a float64
        S[K.LAW] = float(law.address)
        if int(S[K.LAW]) != law.address:
            raise ScaraPinError("the law's address does not fit the workspace")
        S[K.GAINS_AT] = K.layout(n, G.size)["gains"].start
        v["gains"][:] = G
        S[K.HAS_LIMIT] = ctrl.torque_limit is not None
        v["lim"][:] = np.inf if ctrl.torque_limit is None else ctrl.torque_limit
        knee, droop, top = ((np.inf, 0.0, np.inf) if ctrl.torque_curve is None
                            else ctrl.torque_curve)
        v["knee"][:], v["droop"][:], v["vmax"][:] = knee, droop, top
        (S[K.FRICTION], S[K.KC], S[K.FC], S[K.FS], S[K.FT], S[K.KB], S[K.SMOOTH],
         S[K.EPS]) = self.friction.coefficients()
        v["fscale"][:] = self.friction.scales(n)
        S[K.LIMIT] = DIVERGENCE_LIMIT

    def _inputs(self, noise: np.ndarray | None) -> np.ndarray:
        self.S[K.NOISY] = noise is not None
        self.S[K.NOISE_OFF] = len(self.X_table)
        if noise is None:
            return self.X_table
        self.S[K.NOISE_LAST] = len(noise) - 1
        return np.concatenate((self.X_table, np.ascontiguousarray(noise, float).ravel()))

    def run(self, y0: np.ndarray, h: float, n_steps: int, *, integrator: str = "ros2",
            substeps: int = 1, store_every: int = 1, noise: np.ndarray | None = None,
            control_every: int | None = None, control_delay: int = 0, label: str = "",
            progress: Callable[[float], None] | None = None) -> Integration:
        """Integrate ``n_steps`` steps of ``h`` [s] from ``y0`` (3n).

        Parameters
        ----------
        integrator : "ros2" or "rk4" (each step split into ``substeps``; the table's
            spacing is h/substeps for ROS2 and half that for RK4)
        noise : (steps or control samples, 2, n) measurement noise on q and dq, or None
        control_every : sampled-data control every this many steps (ROS2 only)
        control_delay : the computation delay [control samples]: the command computed at
            an instant is applied that many instants later (sampled-data control only)

        The stored u and f at a sample are those of the stage that starts there (the
        noise of that step; the last draw at the end). Raises DivergenceError naming the
        time and the state component.
        """
        n, S = self.n, self.S
        per_step = substeps * (2 if integrator == "rk4" else 1)
        need = n_steps * per_step + 2
        if int(self.X_table[0]) < need:
            raise ScaraPinError(f"the reference table has {int(self.X_table[0])} samples; "
                                f"{n_steps} steps need {need}")
        if integrator not in ("ros2", "rk4"):
            raise ScaraPinError(f"unknown integrator {integrator!r}: expected ros2 or rk4")
        if control_every is not None and (integrator != "ros2" or substeps != 1):
            raise ScaraPinError("sampled-data control runs with integrator 'ros2'")
        if integrator == "ros2" and substeps != 1:
            raise ScaraPinError("ROS2 takes one step per dt (substeps are for RK4)")
        if control_delay and control_every is None:
            raise ScaraPinError("a control delay needs sampled-data control (control_rate)")
        if noise is not None:
            draws = -(-n_steps // control_every) if control_every else n_steps * substeps
            if noise.shape != (draws, 2, n):
                raise ScaraPinError(f"noise must have shape ({draws}, 2, {n}), "
                                    f"got {noise.shape}")
        X = self._inputs(noise)
        n_out = n_steps // store_every + 1
        Y = np.empty(n_out * 5 * n)
        self.views["y"][:] = y0
        hs = h / substeps
        S[K.H], S[K.C] = hs, GAMMA * hs
        S[K.HELD] = 0.0
        S[K.DELAY] = control_delay
        report = max(1, n_steps // 50)
        u_log = None
        if control_every is not None:
            u_log = np.empty(-(-n_steps // control_every) * n)
            bad, k = self._run_sampled(X, Y, h, n_steps, store_every, control_every, u_log,
                                       progress, report)
        elif integrator == "rk4":
            bad, k = self._run_rk4(X, Y, n_steps, substeps, store_every, progress, report)
        elif self.model_term is not None:
            bad, k = self._run_model_based(X, Y, h, n_steps, store_every, progress, report)
        else:
            bad, k = self._run_ros2(X, Y, h, n_steps, store_every, progress, report)
        if bad >= 0:
            raise DivergenceError(
                f"integration diverged at t = {(k + 1) * h:.6g} s: {state_names(n)[bad]} = "
                f"{self.views['y'][bad]:.3g} ({label or integrator}, step {h:.3g} s); "
                + _advice(integrator, control_every))
        T = (np.arange(n_out) * store_every) * h  # as k h, bit for bit
        Y = Y.reshape(n_out, 5 * n)
        held = None if u_log is None else u_log.reshape(-1, n)
        return Integration(T, Y[:, :3 * n], Y[:, 3 * n:4 * n], Y[:, 4 * n:], held, n_steps)

    def compile(self, y0: np.ndarray, h: float, *, integrator: str = "ros2",
                substeps: int = 1, control_every: int | None = None,
                noisy: bool = False) -> float:
        """Compile (or load from the disk cache) every kernel a run with these options
        calls, by one step from ``y0`` whose result is dropped; returns its time [s]. A
        warm process pays microseconds. ``integrator="scipy"``: the point kernels."""
        t0 = time.perf_counter()
        if integrator == "scipy":
            self.rhs(0.0, y0)
            self.jacobian(0.0, y0)
            return time.perf_counter() - t0
        draws = 1 if control_every else substeps
        noise = np.zeros((draws, 2, self.n)) if noisy else None
        try:
            self.run(y0, h, 1, integrator=integrator, substeps=substeps, noise=noise,
                     control_every=control_every)
        except ScaraPinError:
            pass  # the run itself reports it
        return time.perf_counter() - t0

    def _singular(self, k: int, h: float):
        return ScaraPinError(f"ROS2 iteration matrix is singular at t = {k * h:.6g} s")

    def _run_ros2(self, X, Y, h, n_steps, store_every, progress, report):
        """The plain continuous-control ROS2 loop: two Pinocchio calls and two packed
        kernel calls a step."""
        S, b, n = self.S, self.buffers, self.n
        y, y1 = self.views["y"], self.views["y1"]
        q, v, q1, v1 = y[:n], y[n:2 * n], y1[:n], y1[n:2 * n]
        tau, tau2 = self.views["tau"], self.views["tau2"]
        deriv, aba = b.derivatives, b.aba
        stage, finish, _, _ = packed_kernels()
        # X, A, B, Mi, ddq and Y stay referenced (and unmoved) while P is used
        P = K.pointer_table(store_every, {"X": X, "A": b.A, "B": b.B, "Mi": b.Mi,
                                          "ddq": b.ddq, "Y": Y}, plant=self.compiled)
        K.begin_step(S, X, 0, 0)
        K.store(S, Y, 0)
        if self.compiled is not None:
            return self._run_compiled(P, h, n_steps, False, progress, report)
        bad, k = -1, 0
        for start in range(0, n_steps, report):
            for k in range(start, min(start + report, n_steps)):
                deriv(q, v, tau)
                if not stage(S, P, k):
                    raise self._singular(k, h)
                aba(q1, v1, tau2)
                bad = finish(S, P, k)
                if bad >= 0:
                    return bad, k
            if progress is not None:
                progress((k + 1) / n_steps)
        return bad, k

    def _run_sampled(self, X, Y, h, n_steps, store_every, control_every, u_log, progress,
                     report):
        """Sampled-data control: a control instant every ``control_every`` steps (the
        law at the measured state, held), ROS2 on the plant in between; two Pinocchio
        calls and two packed kernel calls a step (three, with a model term to evaluate at
        each instant)."""
        S, b, n, mt = self.S, self.buffers, self.n, self.model_term
        y, y1 = self.views["y"], self.views["y1"]
        q, v, q1, v1 = y[:n], y[n:2 * n], y1[:n], y1[n:2 * n]
        tau, tau2 = self.views["tau"], self.views["tau2"]
        deriv, aba = b.derivatives, b.aba
        stage, _, begin, finish = packed_kernels()
        S[K.TC] = control_every * h
        # X, A, B, Mi, ddq, Y and the log stay referenced (and unmoved) while P is used
        nominal = None if mt is None else mt.compiled
        P = K.pointer_table(store_every, {"X": X, "A": b.A, "B": b.B, "Mi": b.Mi,
                                          "ddq": b.ddq, "Y": Y, "U": u_log},
                            steps=n_steps, control_every=control_every,
                            plant=self.compiled, nominal=nominal)
        if mt is None:
            begin(S, P, 0)
        if self.compiled is not None and (mt is None or nominal is not None):
            bad, k = self._run_compiled(P, h, n_steps, True, progress, report)
            if mt is not None and bad < 0:  # the held torque at the end
                begin(S, P, n_steps)
            return bad, k
        bad, k = -1, 0
        for k in range(n_steps):
            if mt is not None:  # the model term at the measured state, at an instant
                if k % control_every == 0:
                    K.model_input(S, X, 0, 0, k, k // control_every)
                    mt.value()
                begin(S, P, k)
            deriv(q, v, tau)
            if not stage(S, P, k):
                raise self._singular(k, h)
            aba(q1, v1, tau2)
            bad = finish(S, P, k)
            if bad >= 0:
                return bad, k
            if progress is not None and (k + 1) % report == 0:
                progress((k + 1) / n_steps)
        if mt is not None:  # the held torque at the end
            begin(S, P, n_steps)
        return bad, k

    def _run_compiled(self, P, h, n_steps, sampled, progress, report):
        """The plain or ``sampled`` ROS2 loop in compiled code
        (:func:`~scara_pin.engine.kernels.ros2_run_packed`)."""
        return self._in_chunks(
            lambda k0, k1: K.ros2_run_packed(self.S, P, k0, k1, sampled), h, n_steps,
            progress, report)

    def _in_chunks(self, run, h, n_steps, progress, report):
        """``run(k0, k1) -> (code, k)``, a compiled loop over steps k0 to k1 - 1, over
        all steps ``report`` at a time, with progress between; returns (-1 or the
        diverged index, the last step), and raises the errors of the other stop codes."""
        code, k = -1, 0
        for start in range(0, n_steps, report):
            code, k = run(start, min(start + report, n_steps))
            if code == K.SINGULAR:
                raise self._singular(k, h)
            if code == K.NOT_POSITIVE:
                raise DivergenceError(f"M(q) is not positive definite at t = {k * h:.6g} s: "
                                      "check the model's inertias")
            if code >= 0:
                return code, k
            if progress is not None:
                progress((k + 1) / n_steps)
        return code, k

    def _run_model_based(self, X, Y, h, n_steps, store_every, progress, report):
        """ROS2 for a model-based law: the model term (``computeRNEADerivatives`` at
        stage 1, ``rnea`` at stage 2) before the stage's torque; compiled
        (:func:`~scara_pin.engine.kernels.model_based_run_packed`) where the plant and the
        nominal model have generated dynamics, else a third Pinocchio call per stage."""
        S, b, n, mt = self.S, self.buffers, self.n, self.model_term
        v = self.views
        q, dq, q1, v1 = v["y"][:n], v["y"][n:2 * n], v["y1"][:n], v["y1"][n:2 * n]
        tau, tau2 = v["tau"], v["tau2"]
        A, B, Mi, ddq = b.A, b.B, b.Mi, b.ddq
        deriv, aba = b.derivatives, b.aba
        inp, torque = K.model_input, K.stage_torque
        pending, bad, k, P = 0, -1, 0, None
        if self.compiled is not None and mt.compiled is not None:
            P = K.pointer_table(store_every, {"X": X, "A": A, "B": B, "Mi": Mi, "ddq": ddq,
                                              "Y": Y}, plant=self.compiled,
                                nominal=mt.compiled)

            def run(k0, k1):
                nonlocal pending
                code, last, pending = K.model_based_run_packed(S, P, k0, k1, pending)
                return code, last

            bad, k = self._in_chunks(run, h, n_steps, progress, report)
            if bad >= 0:
                return bad, k
        for k in range(0 if P is not None else n_steps):  # the Pinocchio calls from Python
            inp(S, X, 0, 0, k, k)
            mt.partials()
            torque(S, X, 0, 0, k, k, 0, True, True)
            if pending >= 0:
                K.store(S, Y, pending)
                pending = -1
            deriv(q, dq, tau)
            if not K.ros2_stage(S, X, A, B, Mi, ddq, k, k):
                raise self._singular(k, h)
            inp(S, X, 1, 1, k + 1, k)
            mt.value()
            torque(S, X, 1, 1, k + 1, k, 1, False)
            aba(q1, v1, tau2)
            bad = K.ros2_finish(S, X, Mi, ddq, Y, k, k, -1, -1, 0)
            if bad >= 0:
                return bad, k
            pending = K.store_row(k, store_every)
            if progress is not None and (k + 1) % report == 0:
                progress((k + 1) / n_steps)
        if pending >= 0:  # the outputs at the end: the torque a next step would start
            self._stage_torque(X, 0, 0, n_steps, n_steps, True)
            K.store(S, Y, pending)
        return bad, k

    def _stage_torque(self, X, sel, side, i, k, record):
        """The torque of one stage at y (sel 0) or y1 (1) into tau, after the model term
        of a model-based law (``rnea`` at the measured state)."""
        if self.model_term is not None:
            K.model_input(self.S, X, sel, side, i, k)
            self.model_term.value()
        K.stage_torque(self.S, X, sel, side, i, k, 0, False, record)

    def _run_rk4(self, X, Y, n_steps, substeps, store_every, progress, report):
        """Classical RK4, ``substeps`` per step: per stage the torque (and the model term
        of a model-based law), ``aba`` and the kernel's stage."""
        S, n = self.S, self.n
        v = self.views
        q, dq, q1, v1 = v["y"][:n], v["y"][n:2 * n], v["y1"][:n], v["y1"][n:2 * n]
        tau, ddq, aba = v["tau"], self.buffers.ddq, self.buffers.aba
        pending, bad, k = 0, -1, 0
        for k in range(n_steps):
            for j in range(substeps):
                m = k * substeps + j
                i = 2 * m
                for stage, (sel, side, di) in enumerate(K.RK4_STAGES):
                    self._stage_torque(X, sel, side, i + di, m, stage == 0)
                    if pending >= 0:
                        K.store(S, Y, pending)
                        pending = -1
                    aba(q if sel == 0 else q1, dq if sel == 0 else v1, tau)
                    K.rk4_stage(S, ddq, stage)
            bad = K.check(S)
            if bad >= 0:
                return bad, k
            pending = K.store_row(k, store_every)
            if progress is not None and (k + 1) % report == 0:
                progress((k + 1) / n_steps)
        if pending >= 0:  # the outputs at the end: the torque a next substep would start
            self._stage_torque(X, 0, 0, 2 * n_steps * substeps, n_steps * substeps, True)
            K.store(S, Y, pending)
        return bad, k

    # ------------------------------------------------ one point: scipy, RK4's check
    def _at(self, t: float, y: np.ndarray, side: int = 1) -> np.ndarray:
        """Put the reference at t (``side`` -1: its left limit) and the state y in
        place; the one-sample input table."""
        n = self.n
        X = self._X_point
        signals = np.asarray(self.table(t, side), dtype=float)  # (4, n)
        X[1:1 + 4 * n] = signals.reshape(-1)
        X[1 + 4 * n:] = signals.reshape(-1)
        self.S[K.NOISY] = 0.0
        self.S[K.HELD] = 0.0
        self.views["y"][:] = y
        return X

    def rhs(self, t: float, y: np.ndarray, side: int = 1) -> np.ndarray:
        """dy/dt at (t, y), by the kernels and Pinocchio's ``aba`` (scipy's right-hand
        side); ``side = -1`` takes the reference's left limit at t."""
        n, v = self.n, self.views
        self._stage_torque(self._at(t, y, side), 0, 0, 0, 0, True)
        ddq = self.buffers.aba(v["y"][:n], v["y"][n:2 * n], v["tau"])
        rate = v["rate"] if self.controller.adaptive else np.zeros(n)
        return np.concatenate((y[n:2 * n], np.array(ddq, dtype=float), rate))

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        """The dense closed-loop Jacobian d f / d y (3n, 3n): Pinocchio's ABA derivatives
        and the law's partials, assembled by the kernel the ROS2 step uses."""
        n, S, b, v = self.n, self.S, self.buffers, self.views
        X = self._at(t, y)
        if self.model_term is not None:
            K.model_input(S, X, 0, 0, 0, 0)
            self.model_term.partials()
        K.stage_torque(S, X, 0, 0, 0, 0, 0, True, True)
        b.derivatives(v["y"][:n], v["y"][n:2 * n], v["tau"])
        K.assemble(S, b.A, b.B, b.Mi)
        J = np.zeros((3 * n, 3 * n))
        J[:n, n:2 * n] = np.eye(n)
        J[n:2 * n, :n] = v["aq"].reshape(n, n)
        J[n:2 * n, n:2 * n] = v["av"].reshape(n, n)
        if self.controller.adaptive:
            J[n:2 * n, 2 * n:] = b.Mi.reshape(n, n) * v["du_dth"]
            J[2 * n:, :n] = np.diag(-v["dr_de"])
            J[2 * n:, n:2 * n] = np.diag(-v["dr_dde"])
        return J

    def outputs(self, t: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, f) at the states Y (N, 3n) at times t (N,), by the kernels (for the
        variable-step scipy run, whose steps are not the engine's)."""
        n = self.n
        u, f = np.empty((len(t), n)), np.empty((len(t), n))
        for r, (tr, yr) in enumerate(zip(t, Y, strict=True)):
            self.rhs(tr, yr)
            u[r], f[r] = self.views["u_rec"], self.views["f_rec"]
        return u, f


class _ModelTerm:
    """The nominal model's term of a model-based controller, by Pinocchio, into S."""

    def __init__(self, controller: Controller, views: dict) -> None:
        model = controller.model
        self.model, self.data = model, model.createData()
        self.qm, self.vm, self.am = views["qm"], views["vm"], views["am"]
        self.tm, self.dtq, self.dtv, self.cm = (views["tm"], views["dtq"], views["dtv"],
                                                views["cm"])
        self._rnea = functools.partial(pin.rnea, model, self.data)
        #: the nominal model's generated rnea and its derivatives, for the compiled loops
        self.compiled = compiled_dynamics(model)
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
