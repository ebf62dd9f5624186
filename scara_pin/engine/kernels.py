"""The compiled (numba) parts of the closed-loop step: everything but Pinocchio.

The closed loop (see :mod:`scara_pin.engine.fixed_step`) has the state y = [q, dq, x]
(3n; x is the controller's state, tau_hat of APD-SMC, and stays 0 for a law without
one) and

    dy/dt = [dq;  ABA(q, dq, u - f(dq));  r(e, de)],

with the controller's torque u and state rate r from its registered law
(:mod:`scara_pin.control`, called through its address: one compiled kernel for every
controller) and the friction torque f (:func:`scara_pin.dynamics.friction.stribeck`). The plant's
ABA and its derivatives come either from its generated dynamics, called here through their
addresses (:func:`ros2_run_packed`, :func:`model_based_run_packed`: the whole loop
compiled), or from Pinocchio called from Python between the kernels
(``computeABADerivatives``, ``aba``), which write into their own buffers; the kernels
here do the rest in place:

- :func:`begin_step`: u and its partials, f and df/d(dq), tau = u - f at stage 1;
- :func:`ros2_stage`: the ROS2 iteration matrix from Pinocchio's A = d ddq/dq,
  B = d ddq/d dq and M^-1 (:func:`assemble`), reduced to n x n, factorised (LU with
  partial pivoting) and solved for k1; then the stage-2 state y + h k1 and its torque;
- :func:`ros2_finish`: k2, y+ = y + h (1.5 k1 + 0.5 k2), the divergence check, stage 1
  of the next step and the store (state, and the u and f of that stage);
- :func:`ros2_stage_packed`, :func:`ros2_finish_packed`: the same two, for the plain
  loop, with their arrays passed once as a table of addresses (cheaper calls);
- :func:`ros2_run_packed`, :func:`model_based_run_packed`: whole stretches of steps with
  the plant's (and a nominal model's) generated dynamics, no call into Python;
- :func:`rk4_stage`: one RK4 stage (each stage's torque by :func:`stage_torque`);
- :func:`control_sample`: a sampled-data control instant (zero-order hold);
- :func:`model_input` and :func:`stage_torque`: the model-based laws (``gravity``:
  u = law + G(q); ``inverse-dynamics``: u = rnea(q, dq, ddq_ref + a), a from the law),
  whose model term and its partials come from the nominal model's generated
  ``rnea_derivatives`` or ``rnea``, or from a third Pinocchio call per stage, into S;
- :func:`assemble`: the Jacobian's blocks (the ROS2 step's, and at one point for
  scipy's Jacobian and RK4's stability check).

ROS2 (Verwer et al., SIAM J. Sci. Comput. 20, 1999), gamma = 1 + 1/sqrt(2), c = gamma h:
W = I - c J,  W k1 = f(t, y) + c f_t,  W k2 = f(t + h, y + h k1) - 2 k1 - c f_t.
With J = [[0, I, 0], [Aq, Av, Ax], [-Dq, -Dv, 0]] (Ax = M^-1 du/dx, Dq = dr/de and
Dv = dr/d(de), diagonal) the system in k = [kq, kv, kx] reduces to one n x n solve:

    (I - c Av - c^2 Aq + c^2 Ax (c Dq + Dv)) kv = rv + c Aq rq + c Ax (rx - c Dq rq),
    kq = rq + c kv,   kx = rx - c (Dq rq + (c Dq + Dv) kv).

All arrays are 1-D: the workspace ``S`` (scalars, buffers and the law's parameters at
the offsets of :func:`layout`), the inputs ``X`` (reference table and noise),
Pinocchio's row-major matrices (``Data`` holds them as RowMatrixXs: A[i n + j]) and
the output ``Y`` (time-first, 5n per row: q, dq, x, u, f).
Compiled once and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ..control.law import LAW_OUTPUTS
from ..dynamics.friction import stribeck

# ------------------------------------------------------------------ layout of S
# scalar slots
N, STATEFUL, HAS_LIMIT, FRICTION, SMOOTH, HELD, RATES = range(7)
KC, FC, FS, FT, KB, EPS, NOISY, LIMIT, NOISE_OFF, NOISE_LAST, BAD, C, H = range(7, 20)
#: MODEL: the law's model term, 0 none, 1 gravity (u + G(q)), 2 inverse dynamics
#: (u = rnea(q, dq, ddq_ref + a)); LAW: the law's address; GAINS_AT: offset of its G
MODEL, LAW, GAINS_AT = 20, 21, 22
#: TC: the sample period of sampled-data control [s]
TC = 23
#: the law's outputs (out[0:7] of :mod:`scara_pin.control.law`)
OUT = 24
#: DELAY: the computation delay of sampled-data control [control samples]
DELAY = OUT + LAW_OUTPUTS + 1
HEADER = DELAY + 1
# vector slots, in units of n from HEADER: name -> (index, length in n)
_VECTORS = (("lim", 1), ("y", 3), ("y1", 3), ("tau", 1), ("tau2", 1), ("k1", 3),
            ("cft", 3), ("acc", 3), ("kst", 3), ("du_de", 1), ("du_dde", 1), ("du_dth", 1),
            ("df", 1), ("da_de", 1), ("da_dde", 1), ("dr_de", 1), ("dr_dde", 1),
            ("u_held", 1), ("u_rec", 1), ("f_rec", 1), ("rate", 1), ("rhs", 1), ("piv", 1),
            ("qm", 1), ("vm", 1), ("am", 1), ("tm", 1), ("free", 1), ("fscale", 1),
            ("knee", 1), ("droop", 1), ("vmax", 1))
#: n x n matrices after the vectors: the LU, the model term's partials (from Pinocchio's
#: RNEA derivatives: dtau/dq, dtau/dv, M) and the closed-loop blocks Aq, Av; then the
#: law's parameters G
MATRICES = ("lu", "dtq", "dtv", "cm", "aq", "av")
SLOTS: dict[str, tuple[int, int]] = {}
_at = 0
for _name, _len in _VECTORS:
    SLOTS[_name] = (_at, _len)
    _at += _len
VECTOR_UNITS = _at  # then the n x n LU


def layout(n: int, n_params: int = 0) -> dict[str, slice]:
    """Slices of the workspace S for ``n`` joints and a law of ``n_params``
    parameters (Python side: views, sizes)."""
    out = {name: slice(HEADER + at * n, HEADER + (at + ln) * n)
           for name, (at, ln) in SLOTS.items()}
    for k, name in enumerate(MATRICES):
        m0 = HEADER + VECTOR_UNITS * n + k * n * n
        out[name] = slice(m0, m0 + n * n)
    g0 = HEADER + VECTOR_UNITS * n + len(MATRICES) * n * n
    out["gains"] = slice(g0, g0 + n_params)
    return out


def workspace_size(n: int, n_params: int = 0) -> int:
    return HEADER + VECTOR_UNITS * n + len(MATRICES) * n * n + n_params


_O = {name: at for name, (at, _) in SLOTS.items()}
_LIM, _Y, _Y1, _TAU, _TAU2, _K1, _CFT = (_O[k] for k in ("lim", "y", "y1", "tau", "tau2",
                                                         "k1", "cft"))
_ACC, _KST, _DUE, _DUDE, _DUTH, _DF = (_O[k] for k in ("acc", "kst", "du_de", "du_dde",
                                                       "du_dth", "df"))
_DAE, _DADE, _DRE, _DRDE = (_O[k] for k in ("da_de", "da_dde", "dr_de", "dr_dde"))
_UH, _UREC, _FREC, _RHS, _PIV = (_O[k] for k in ("u_held", "u_rec", "f_rec", "rhs", "piv"))
_RATE = _O["rate"]
_QM, _VM, _AM, _TM, _FREE = (_O[k] for k in ("qm", "vm", "am", "tm", "free"))
_FSCALE = _O["fscale"]
_KNEE, _DROOP, _VMAX = _O["knee"], _O["droop"], _O["vmax"]

jit = numba.njit(cache=True, nogil=True)


@intrinsic
def _call_law(typingctx, address, gains, n, j, e, de, x, vd, out):
    """Call the law at ``address`` (a cfunc of LAW_SIGNATURE) with the parameters and
    outputs at the addresses ``gains`` and ``out``."""
    sig = types.void(types.int64, types.int64, types.int64, types.int64, types.float64,
                     types.float64, types.float64, types.float64, types.int64)

    def codegen(context, builder, signature, args):
        dbl, i64 = ir.DoubleType(), ir.IntType(64)
        fnty = ir.FunctionType(ir.VoidType(), [dbl.as_pointer(), i64, i64, dbl, dbl, dbl,
                                               dbl, dbl.as_pointer()])
        a_, g_, n_, j_, e_, de_, x_, vd_, o_ = args
        fn = builder.inttoptr(a_, fnty.as_pointer())
        builder.call(fn, [builder.inttoptr(g_, dbl.as_pointer()), n_, j_, e_, de_, x_, vd_,
                          builder.inttoptr(o_, dbl.as_pointer())])
        return context.get_dummy_value()
    return sig, codegen


@jit
def _law(S, j, e, de, x, vd):
    """The registered law of joint j into S[OUT:OUT+7] (see :mod:`scara_pin.control.law`)."""
    base = S.ctypes.data
    _call_law(int(S[LAW]), base + 8 * int(S[GAINS_AT]), int(S[N]), j, e, de, x, vd,
              base + 8 * OUT)


@jit
def _o(n, unit):
    return HEADER + unit * n


@jit
def _mat(n, k):
    """Offset of the k-th n x n matrix (0 LU, 1 dtau/dq, 2 dtau/dv, 3 M, 4 Aq, 5 Av)."""
    return HEADER + VECTOR_UNITS * n + k * n * n


@jit
def _ref(X, side, i, signal, j, n):
    """Reference table X[side, i, signal, j]: signal 0 qd, 1 dqd, 2 d qd/dt, 3 d dqd/dt."""
    nt = int(X[0])
    return X[1 + ((side * nt + i) * 4 + signal) * n + j]


@jit
def _noise(S, X, k, which, j, n):
    """Noise draw k (the last one past the end) on q (which 0) or dq (1) of joint j."""
    if S[NOISY] == 0.0:
        return 0.0
    k = min(k, int(S[NOISE_LAST]))
    return X[int(S[NOISE_OFF]) + (k * 2 + which) * n + j]


@jit
def _errors(S, X, ys, side, i, k, j, n):
    """(e, de) of joint j at the state S[ys:], as measured (reference minus state minus
    the noise of draw k)."""
    e = (_ref(X, side, i, 0, j, n) - S[ys + j]) - _noise(S, X, k, 0, j, n)
    de = (_ref(X, side, i, 1, j, n) - S[ys + n + j]) - _noise(S, X, k, 1, j, n)
    return e, de


@jit
def _friction(S, v, j, n):
    """(f, df/dv) of joint j (Eq. 4.11, with the sign and factor of S, times the joint's
    factor in the fscale slot)."""
    if S[FRICTION] == 0.0:
        return 0.0, 0.0
    f, df = stribeck(v, S[KC], S[FC], S[FS], S[FT], S[KB], S[SMOOTH], S[EPS])
    k = S[_o(n, _FSCALE) + j]
    return k * f, k * df


@jit
def _limit_at(S, j, n, v):
    """Joint j's torque limit at joint speed v and the limit's fall per unit speed
    (-d lim / d|v| >= 0): the peak S[lim] up to the knee speed, then falling by S[droop]
    per rad/s (m/s) to the top speed S[vmax], and 0 beyond (an actuator's torque-speed
    curve, :meth:`~scara_pin.model.actuators.Actuator.torque_available`)."""
    lim = S[_o(n, _LIM) + j]
    w = abs(v)
    knee = S[_o(n, _KNEE) + j]
    if w <= knee:
        return lim, 0.0
    if w > S[_o(n, _VMAX) + j]:
        return 0.0, 0.0
    droop = S[_o(n, _DROOP) + j]
    return max(lim - droop * (w - knee), 0.0), droop


@jit
def _torque(S, X, ys, side, i, k, out, partials, friction=True, record=False):
    """tau = u - f at the state S[ys:ys+3n] and reference (side, i); noise of draw k
    (u alone without ``friction``), into S[out:out+n].

    With ``partials`` also stores du/de, du/d(de), du/dx, df/d(dq) and the state rate's
    partials; with ``record``, u and f (the outputs of a stored sample). Under
    sampled-data control (HELD) u is the held torque and its partials are 0.
    """
    n = int(S[N])
    held = S[HELD] != 0.0
    model = S[MODEL]
    for j in range(n):
        v = S[ys + n + j]
        f, df = _friction(S, v, j, n)
        if held:
            u = S[_o(n, _UH) + j]
            due = 0.0
            dude = 0.0
            duth = 0.0
            if partials:
                S[_o(n, _FREE) + j] = 0.0
        else:
            if model == 2.0:  # inverse dynamics: the law acts through M, in tm
                u = S[_o(n, _TM) + j]
                due = 0.0
                dude = 0.0
                duth = 0.0
            else:
                e, de = _errors(S, X, ys, side, i, k, j, n)
                _law(S, j, e, de, S[ys + 2 * n + j], _ref(X, side, i, 1, j, n))
                u = S[OUT]
                due = S[OUT + 1]
                dude = S[OUT + 2]
                duth = S[OUT + 3]
                S[_o(n, _RATE) + j] = S[OUT + 4]
                if partials:
                    S[_o(n, _DRE) + j] = S[OUT + 5]
                    S[_o(n, _DRDE) + j] = S[OUT + 6]
                if model == 1.0:  # + G(q)
                    u += S[_o(n, _TM) + j]
            free = 1.0
            if S[HAS_LIMIT] != 0.0:
                # the limit along the torque-speed curve at the joint speed v: the peak
                # up to the knee, falling by `droop` per unit speed beyond it, 0 past
                # the top speed
                lim, slope = _limit_at(S, j, n, v)
                free = 1.0 if abs(u) < lim else 0.0
                if free == 0.0 and slope != 0.0:
                    # on the curve u = sign(u) lim(|v|): d tau / d dq gains
                    # sign(u) lim'(|v|) sign(v), kept with the friction's slope
                    df += (1.0 if u > 0 else -1.0) * slope * (1.0 if v > 0 else -1.0)
                u = min(max(u, -lim), lim)
                due *= free
                dude *= free
                duth *= free
            if partials:
                S[_o(n, _FREE) + j] = free
        S[out + j] = u - f if friction else u
        if partials:
            S[_o(n, _DUE) + j] = due
            S[_o(n, _DUDE) + j] = dude
            S[_o(n, _DUTH) + j] = duth
            S[_o(n, _DF) + j] = df
        if record:
            S[_o(n, _UREC) + j] = u
            S[_o(n, _FREC) + j] = f


@jit
def _rate(S, j, n):
    """dx_j/dt of the law, from the last torque evaluated (every caller evaluates the
    torque at the same state, reference and noise first); 0 for a law without state, or
    when held."""
    if S[STATEFUL] == 0.0 or S[HELD] != 0.0:
        return 0.0
    return S[_o(n, _RATE) + j]


@jit
def begin_step(S, X, i, k):
    """Stage 1 of a step at reference index i (right limit), noise draw k: tau and the
    partials, from the state y (u and f recorded)."""
    n = int(S[N])
    _torque(S, X, _o(n, _Y), 0, i, k, _o(n, _TAU), True, True, True)


@jit
def model_input(S, X, sel, side, i, k):
    """The nominal model's input at the state y (sel 0) or y1 (sel 1), as measured (with
    the noise of draw k): q_m = q + n_q, and for an inverse-dynamics law v_m = dq + n_dq
    and a_m = ddq_ref + a (a from the law, its partials kept); v_m = a_m = 0 for G(q)."""
    n = int(S[N])
    ys = _o(n, _Y) if sel == 0 else _o(n, _Y1)
    for j in range(n):
        S[_o(n, _QM) + j] = S[ys + j] + _noise(S, X, k, 0, j, n)
        if S[MODEL] == 2.0:
            S[_o(n, _VM) + j] = S[ys + n + j] + _noise(S, X, k, 1, j, n)
            e, de = _errors(S, X, ys, side, i, k, j, n)
            _law(S, j, e, de, S[ys + 2 * n + j], _ref(X, side, i, 1, j, n))
            S[_o(n, _AM) + j] = _ref(X, side, i, 3, j, n) + S[OUT]
            S[_o(n, _DAE) + j] = S[OUT + 1]
            S[_o(n, _DADE) + j] = S[OUT + 2]
        else:
            S[_o(n, _VM) + j] = 0.0
            S[_o(n, _AM) + j] = 0.0


@jit
def stage_torque(S, X, sel, side, i, k, out, partials, record=False):
    """tau = u - f at y (sel 0) or y1 (sel 1) into tau (out 0) or tau2 (out 1): the
    torque of a stage (of a model-based law, after its model term is in tm)."""
    n = int(S[N])
    ys = _o(n, _Y) if sel == 0 else _o(n, _Y1)
    _torque(S, X, ys, side, i, k, _o(n, _TAU) if out == 0 else _o(n, _TAU2), partials,
            True, record)


@jit
def _lu_solve(S, n, b):
    """Solve (LU from _factor) x = S[b:b+n] in place."""
    lu = _mat(n, 0)
    piv = _o(n, _PIV)
    for r in range(n):
        p = int(S[piv + r])
        if p != r:
            t = S[b + r]
            S[b + r] = S[b + p]
            S[b + p] = t
    for r in range(n):
        acc = S[b + r]
        for m in range(r):
            acc -= S[lu + r * n + m] * S[b + m]
        S[b + r] = acc
    for r in range(n - 1, -1, -1):
        acc = S[b + r]
        for m in range(r + 1, n):
            acc -= S[lu + r * n + m] * S[b + m]
        S[b + r] = acc / S[lu + r * n + r]


@jit
def _factor(S, n):
    """LU with partial pivoting of S[lu] (n x n, row-major) in place; False if singular."""
    lu = _mat(n, 0)
    piv = _o(n, _PIV)
    for c in range(n):
        p = c
        best = abs(S[lu + c * n + c])
        for r in range(c + 1, n):
            a = abs(S[lu + r * n + c])
            if a > best:
                best = a
                p = r
        S[piv + c] = p
        if best == 0.0 or not math.isfinite(best):
            return False
        if p != c:
            for m in range(n):
                t = S[lu + c * n + m]
                S[lu + c * n + m] = S[lu + p * n + m]
                S[lu + p * n + m] = t
        d = S[lu + c * n + c]
        for r in range(c + 1, n):
            f = S[lu + r * n + c] / d
            S[lu + r * n + c] = f
            for m in range(c + 1, n):
                S[lu + r * n + m] -= f * S[lu + c * n + m]
    return True


@jit
def _integrates_state(S):
    return S[STATEFUL] != 0.0 and S[HELD] == 0.0


@jit
def _reduced_solve(S, Mi, n, c, rq0, rv0, rt0, out):
    """Solve W k = r for the 3n-vector r at S[rq0], S[rv0], S[rt0] (see module doc),
    with the factorised reduced matrix; k into S[out:out+3n]."""
    rhs = _o(n, _RHS)
    dre, drde = _o(n, _DRE), _o(n, _DRDE)
    stateful = _integrates_state(S)
    aqs = _mat(n, 4)
    for r in range(n):
        acc = S[rv0 + r]
        for m in range(n):
            acc += c * S[aqs + r * n + m] * S[rq0 + m]
            if stateful:
                ax = Mi[r * n + m] * S[_o(n, _DUTH) + m]
                acc += c * ax * (S[rt0 + m] - c * S[dre + m] * S[rq0 + m])
        S[rhs + r] = acc
    _lu_solve(S, n, rhs)
    for j in range(n):
        kv = S[rhs + j]
        S[out + n + j] = kv
        S[out + j] = S[rq0 + j] + c * kv
        if stateful:
            dq = S[dre + j]
            S[out + 2 * n + j] = S[rt0 + j] - c * (dq * S[rq0 + j]
                                                   + (c * dq + S[drde + j]) * kv)
        else:
            S[out + 2 * n + j] = 0.0


@jit
def assemble(S, A, B, Mi):
    """The closed loop's blocks Aq = d ddq/dq and Av = d ddq/d(dq) into S, from
    Pinocchio's A, B, M^-1 and the partials of the last torque with ``partials``:
    Aq = A - M^-1 diag(du/de), Av = B - M^-1 diag(du/d de + df/d dq), plus, for a
    model-based law, M^-1 diag(free) times the model term's partials (for inverse
    dynamics, d rnea/dq - M diag(da/de) and d rnea/d dq - M diag(da/d de))."""
    n = int(S[N])
    model = S[MODEL]
    dtq, dtv, cm, aqs, avs = _mat(n, 1), _mat(n, 2), _mat(n, 3), _mat(n, 4), _mat(n, 5)
    free = _o(n, _FREE)
    for r in range(n):
        for m in range(n):
            aq = A[r * n + m] - Mi[r * n + m] * S[_o(n, _DUE) + m]
            av = B[r * n + m] - Mi[r * n + m] * (S[_o(n, _DUDE) + m] + S[_o(n, _DF) + m])
            if model != 0.0:  # d(model term)/dq and /d dq, full: M^-1 diag(free) P
                for m2 in range(n):
                    pq = S[dtq + m2 * n + m]
                    pv = S[dtv + m2 * n + m]
                    if model == 2.0:
                        pq -= S[cm + m2 * n + m] * S[_o(n, _DAE) + m]
                        pv -= S[cm + m2 * n + m] * S[_o(n, _DADE) + m]
                    w_ = Mi[r * n + m2] * S[free + m2]
                    aq += w_ * pq
                    av += w_ * pv
            S[aqs + r * n + m] = aq
            S[avs + r * n + m] = av


@jit
def ros2_stage(S, X, A, B, Mi, ddq, i, k):
    """After ``computeABADerivatives`` at stage 1: factorise, k1, the stage-2 state and
    its torque (reference index i + 1, left limit). False if W is singular."""
    n = int(S[N])
    c = S[C]
    h = S[H]
    stateful = _integrates_state(S)
    lu = _mat(n, 0)
    y = _o(n, _Y)
    model = S[MODEL]
    cm, aqs, avs = _mat(n, 3), _mat(n, 4), _mat(n, 5)
    dre, drde = _o(n, _DRE), _o(n, _DRDE)
    free = _o(n, _FREE)
    assemble(S, A, B, Mi)
    for r in range(n):
        for m in range(n):
            w = -c * S[avs + r * n + m] - c * c * S[aqs + r * n + m]
            if stateful:
                ax = Mi[r * n + m] * S[_o(n, _DUTH) + m]
                w += c * c * ax * (c * S[dre + m] + S[drde + m])
            if r == m:
                w += 1.0
            S[lu + r * n + m] = w
    if not _factor(S, n):
        return False
    # r1 = f(t, y) + c f_t  into acc (q, v, x blocks)
    acc = _o(n, _ACC)
    cft = _o(n, _CFT)
    rates = S[RATES] != 0.0 and S[HELD] == 0.0
    for j in range(n):
        S[cft + j] = 0.0
        if rates:
            ftv = 0.0
            for m in range(n):
                ftv += Mi[j * n + m] * (S[_o(n, _DUE) + m] * _ref(X, 0, i, 2, m, n)
                                        + S[_o(n, _DUDE) + m] * _ref(X, 0, i, 3, m, n))
                if model == 2.0:  # an inverse-dynamics law acts through M
                    acc_m = 0.0
                    for m2 in range(n):
                        acc_m += S[cm + m * n + m2] * (
                            S[_o(n, _DAE) + m2] * _ref(X, 0, i, 2, m2, n)
                            + S[_o(n, _DADE) + m2] * _ref(X, 0, i, 3, m2, n))
                    ftv += Mi[j * n + m] * S[free + m] * acc_m
            S[cft + n + j] = c * ftv
            if stateful:
                S[cft + 2 * n + j] = c * (S[dre + j] * _ref(X, 0, i, 2, j, n)
                                          + S[drde + j] * _ref(X, 0, i, 3, j, n))
            else:
                S[cft + 2 * n + j] = 0.0
        else:
            S[cft + n + j] = 0.0
            S[cft + 2 * n + j] = 0.0
    for j in range(n):
        S[acc + j] = S[y + n + j]
        S[acc + n + j] = ddq[j] + S[cft + n + j]
        S[acc + 2 * n + j] = _rate(S, j, n) + S[cft + 2 * n + j]
    k1 = _o(n, _K1)
    _reduced_solve(S, Mi, n, c, acc, acc + n, acc + 2 * n, k1)
    y1 = _o(n, _Y1)
    for j in range(3 * n):
        S[y1 + j] = S[y + j] + h * S[k1 + j]
    if model == 0.0 or S[HELD] != 0.0:  # a model-based torque needs Pinocchio first
        _torque(S, X, y1, 1, i + 1, k, _o(n, _TAU2), False)
    return True


@jit
def _check(S):
    """Divergence check of y: the index of the first component that is not finite or
    beyond LIMIT, or -1."""
    n = int(S[N])
    y = _o(n, _Y)
    limit = S[LIMIT]
    for j in range(3 * n):
        v = S[y + j]
        if not math.isfinite(v) or abs(v) > limit:
            S[BAD] = j
            return j
    return -1


@jit
def store_state(S, Y, row):
    """The state y into row ``row`` of Y (5n wide: q, dq, x, u, f)."""
    n = int(S[N])
    y = _o(n, _Y)
    for j in range(3 * n):
        Y[row * 5 * n + j] = S[y + j]


@jit
def store_outputs(S, Y, row):
    """The recorded u and f into row ``row`` of Y."""
    n = int(S[N])
    for j in range(n):
        Y[row * 5 * n + 3 * n + j] = S[_o(n, _UREC) + j]
        Y[row * 5 * n + 4 * n + j] = S[_o(n, _FREC) + j]


@jit
def store(S, Y, row):
    """Row ``row`` of Y: the state y and the recorded u and f."""
    store_state(S, Y, row)
    store_outputs(S, Y, row)


@jit
def ros2_finish(S, X, Mi, ddq2, Y, i, k, row, next_i, next_k):
    """After ``aba`` at stage 2: k2, the new state, the divergence check and, with
    ``next_i`` >= 0 (a law without a model term), stage 1 of the next step and the store
    at ``row`` >= 0. Returns -1, or the index of the state component that diverged."""
    n = int(S[N])
    c = S[C]
    h = S[H]
    y = _o(n, _Y)
    y1 = _o(n, _Y1)
    k1 = _o(n, _K1)
    cft = _o(n, _CFT)
    acc = _o(n, _ACC)
    for j in range(n):  # r2 = f(t + h, y1) - 2 k1 - c f_t
        S[acc + j] = S[y1 + n + j] - 2.0 * S[k1 + j] - S[cft + j]
        S[acc + n + j] = ddq2[j] - 2.0 * S[k1 + n + j] - S[cft + n + j]
        S[acc + 2 * n + j] = (_rate(S, j, n)
                              - 2.0 * S[k1 + 2 * n + j] - S[cft + 2 * n + j])
    kst = _o(n, _KST)
    _reduced_solve(S, Mi, n, c, acc, acc + n, acc + 2 * n, kst)
    for j in range(3 * n):
        S[y + j] = S[y + j] + h * (1.5 * S[k1 + j] + 0.5 * S[kst + j])
    bad = _check(S)
    if bad >= 0:
        return bad
    if next_i >= 0 and S[MODEL] == 0.0:
        _torque(S, X, y, 0, next_i, next_k, _o(n, _TAU), True, True, True)
        if row >= 0:
            store(S, Y, row)
    return -1


# ------------------------------------------------ the ROS2 loops, packed
# A numba call costs about 0.15 us per array argument to type and unbox. The ROS2 loops,
# the hot path of every study run and sweep, pass their seven arrays once, as addresses
# in an int64 table P, and each step makes two or three calls with three arguments.
# P = [store_every, control_every (0: continuous), steps, 0, then (address, length) of
# X, A, B, Mi, ddq, Y, U]: the caller keeps those arrays alive and unmoved while P is used
# (see :func:`pointer_table`). U is the log of held torques (sampled-data control).
PACKED_ARRAYS = ("X", "A", "B", "Mi", "ddq", "Y", "U")
_P_HEADER = 4
#: after the arrays (addresses): the compiled plant's derivatives and aba and its
#: parameters; the nominal model's rnea, its parameters and its rnea_derivatives
_P_PLANT = _P_HEADER + 2 * len(PACKED_ARRAYS)


@intrinsic
def _void_pointer(typingctx, address):
    """An int64 address as a void pointer (for numba.carray)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(address), codegen


@jit
def _packed(P, j):
    """The j-th array of the table P (in the order of PACKED_ARRAYS), as a float64 view."""
    at = _P_HEADER + 2 * j
    return numba.carray(_void_pointer(P[at]), (P[at + 1],), dtype=np.float64)


def pointer_table(store_every: int, arrays: dict[str, np.ndarray], *, steps: int = 0,
                  control_every: int = 0, plant=None, nominal=None) -> np.ndarray:
    """The table P of the packed kernels: C-contiguous float64 arrays only (U may be
    left out of a continuous run). ``plant`` and ``nominal`` (a model-based law's
    model): :class:`~scara_pin.dynamics.codegen.CompiledDynamics` for :func:`ros2_run_packed`
    (their parameters stay referenced by them)."""
    P = np.zeros(_P_PLANT + 6, dtype=np.int64)
    P[:3] = store_every, control_every, steps
    for j, name in enumerate(PACKED_ARRAYS):
        a = arrays.get(name, _NO_LOG if name == "U" else None)
        if a is None or a.dtype != np.float64 or a.ndim != 1 or not a.flags.c_contiguous:
            raise TypeError(f"{name} must be a 1-D C-contiguous float64 array")
        P[_P_HEADER + 2 * j], P[_P_HEADER + 2 * j + 1] = a.ctypes.data, a.size
    if plant is not None:
        P[_P_PLANT:_P_PLANT + 3] = (plant.derivatives_address, plant.aba_address,
                                    plant.P.ctypes.data)
    if nominal is not None:
        P[_P_PLANT + 3:] = (nominal.rnea_address, nominal.P.ctypes.data,
                            nominal.rnea_derivatives_address)
    return P


_NO_LOG = np.zeros(1)


#: The argument types of the packed kernels: S, P, k.
PACKED_SIGNATURE = (types.float64[::1], types.int64[::1], types.int64)


def compiled(kernel):
    """The compiled function of a packed kernel for :data:`PACKED_SIGNATURE`, called
    without numba's per-call type dispatch (about 0.25 us a call); the dispatcher itself
    if numba offers no such entry point. Only for arguments of exactly those types."""
    kernel.compile(PACKED_SIGNATURE)
    overload = getattr(kernel, "overloads", {}).get(PACKED_SIGNATURE)
    return getattr(overload, "entry_point", None) or kernel


@jit
def store_row(k, every):
    """The store row after step k (0-based), or -1 when step k + 1 is not stored."""
    return (k + 1) // every if (k + 1) % every == 0 else -1


@jit
def ros2_stage_packed(S, P, k):
    """:func:`ros2_stage` of step k (reference index k; the noise draw k, which a held
    torque does not use)."""
    return ros2_stage(S, _packed(P, 0), _packed(P, 1), _packed(P, 2), _packed(P, 3),
                      _packed(P, 4), k, k)


@jit
def ros2_finish_packed(S, P, k):
    """:func:`ros2_finish` of step k of the plain loop: stores every P[0]-th state, and
    begins step k + 1."""
    return ros2_finish(S, _packed(P, 0), _packed(P, 3), _packed(P, 4), _packed(P, 5), k, k,
                       store_row(k, P[0]), k + 1, k + 1)


@jit
def sampled_begin_packed(S, P, k):
    """Step k of the sampled-data loop up to Pinocchio: the state stored (every P[0]-th,
    before the instant's update of x), the control instant every P[1]-th step (before
    step P[2]; the held torque logged in U, x += Tc r) and stage 1's torque, whose u and f
    complete the stored row. A model-based law's term must be in S first (see
    :func:`model_input`)."""
    every, control_every = P[0], P[1]
    X, Y = _packed(P, 0), _packed(P, 5)
    row = k // every if k % every == 0 else -1
    if row >= 0:
        store_state(S, Y, row)
    if k % control_every == 0 and k < P[2]:
        sample = k // control_every
        control_sample(S, X, k, sample, S[TC], _packed(P, 6), sample)
    begin_step(S, X, k, 0)
    if row >= 0:
        store_outputs(S, Y, row)


@jit
def sampled_finish_packed(S, P, k):
    """:func:`ros2_finish` of step k of the sampled-data loop, then (a law without a model
    term) :func:`sampled_begin_packed` of step k + 1. Returns -1 or the diverged index."""
    bad = ros2_finish(S, _packed(P, 0), _packed(P, 3), _packed(P, 4), _packed(P, 5), k, 0,
                      -1, -1, 0)
    if bad < 0 and S[MODEL] == 0.0:
        sampled_begin_packed(S, P, k + 1)
    return bad


@intrinsic
def _call_derivatives(typingctx, address, P, q, v, tau, A, B, Mi, ddq):
    """The compiled plant's ``derivatives`` at ``address`` (a cfunc of
    :data:`scara_pin.dynamics.codegen.DERIVATIVES_SIGNATURE`), or a nominal model's
    ``rnea_derivatives`` (the same signature), on the arrays at the addresses given;
    returns its result (0: M not positive definite)."""
    return types.int64(*([types.int64] * 9)), _pointer_call(8)


@intrinsic
def _call_aba(typingctx, address, P, q, v, tau, ddq):
    """The compiled plant's ``aba`` or ``rnea`` (:data:`scara_pin.dynamics.codegen.ABA_SIGNATURE`,
    :data:`~scara_pin.dynamics.codegen.RNEA_SIGNATURE`)."""
    return types.int64(*([types.int64] * 6)), _pointer_call(5)


def _pointer_call(arity: int):
    def codegen(context, builder, signature, args):
        dbl = ir.DoubleType().as_pointer()
        fnty = ir.FunctionType(ir.IntType(64), [dbl] * arity)
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(fn, [builder.inttoptr(a, dbl) for a in args[1:]])
    return codegen


@jit
def _state_addresses(S, n):
    """The addresses in S of y's q (and dq after it), y1's, tau, tau2, and the model
    term's q_m, v_m, a_m and tau_m: what the compiled plant functions read and write."""
    base = S.ctypes.data
    return (base + 8 * _o(n, _Y), base + 8 * _o(n, _Y1), base + 8 * _o(n, _TAU),
            base + 8 * _o(n, _TAU2), base + 8 * _o(n, _QM), base + 8 * _o(n, _VM),
            base + 8 * _o(n, _AM), base + 8 * _o(n, _TM))


#: What :func:`ros2_run_packed` returns besides a diverged index (>= 0) or -1 (done).
SINGULAR, NOT_POSITIVE = -2, -3


@jit
def ros2_run_packed(S, P, k0, k1, sampled):
    """Steps k0 to k1 - 1 of the plain loop of a law without a model term (``sampled``
    False) or of the sampled-data loop, with the compiled plant of P (no call into
    Python): its derivatives at y, :func:`ros2_stage_packed`, its ``aba`` at the
    stage-2 state, and the finish. Under sampled-data control a model-based law's term
    (the nominal model's compiled ``rnea``) is evaluated at each control instant, before
    :func:`sampled_begin_packed`. Returns (-1, k1 - 1), or (code, k) at the step k that
    stopped: a diverged index, SINGULAR (the iteration matrix) or NOT_POSITIVE (M)."""
    n = int(S[N])
    q, q1, tau, tau2, qm, vm, am, tm = _state_addresses(S, n)
    A, B, Mi, ddq = P[_P_HEADER + 2], P[_P_HEADER + 4], P[_P_HEADER + 6], P[_P_HEADER + 8]
    derivatives, aba, par = P[_P_PLANT], P[_P_PLANT + 1], P[_P_PLANT + 2]
    rnea, nominal = P[_P_PLANT + 3], P[_P_PLANT + 4]
    model = S[MODEL] != 0.0
    control_every = P[1]
    for k in range(k0, k1):
        if sampled and model:
            if k % control_every == 0:
                model_input(S, _packed(P, 0), 0, 0, k, k // control_every)
                _call_aba(rnea, nominal, qm, vm, am, tm)
            sampled_begin_packed(S, P, k)
        if _call_derivatives(derivatives, par, q, q + 8 * n, tau, A, B, Mi, ddq) == 0:
            return NOT_POSITIVE, k
        if not ros2_stage_packed(S, P, k):
            return SINGULAR, k
        if _call_aba(aba, par, q1, q1 + 8 * n, tau2, ddq) == 0:
            return NOT_POSITIVE, k
        bad = sampled_finish_packed(S, P, k) if sampled else ros2_finish_packed(S, P, k)
        if bad >= 0:
            return bad, k
    return -1, k1 - 1


@jit
def model_based_run_packed(S, P, k0, k1, pending):
    """Steps k0 to k1 - 1 of the continuous ROS2 loop of a model-based law, compiled:
    per stage the model term (the nominal model's generated ``rnea_derivatives`` at
    stage 1, ``rnea`` at stage 2) before the stage's torque, and the plant's generated
    dynamics. ``pending``: the store row owed before the step (-1 none). Returns (code,
    k, pending) as :func:`ros2_run_packed` does, and the row then owed."""
    n = int(S[N])
    base = S.ctypes.data
    q, q1, tau, tau2, qm, vm, am, tm = _state_addresses(S, n)
    dtq, dtv, cm = base + 8 * _mat(n, 1), base + 8 * _mat(n, 2), base + 8 * _mat(n, 3)
    X, A, B, Mi, ddq, Y = (_packed(P, 0), _packed(P, 1), _packed(P, 2), _packed(P, 3),
                           _packed(P, 4), _packed(P, 5))
    pA, pB, pMi, pddq = (P[_P_HEADER + 2], P[_P_HEADER + 4], P[_P_HEADER + 6],
                         P[_P_HEADER + 8])
    derivatives, aba, par = P[_P_PLANT], P[_P_PLANT + 1], P[_P_PLANT + 2]
    rnea, nominal, rnea_derivatives = P[_P_PLANT + 3], P[_P_PLANT + 4], P[_P_PLANT + 5]
    every = P[0]
    for k in range(k0, k1):
        model_input(S, X, 0, 0, k, k)
        _call_derivatives(rnea_derivatives, nominal, qm, vm, am, tm, dtq, dtv, cm)
        stage_torque(S, X, 0, 0, k, k, 0, True, True)
        if pending >= 0:
            store(S, Y, pending)
            pending = -1
        if _call_derivatives(derivatives, par, q, q + 8 * n, tau, pA, pB, pMi, pddq) == 0:
            return NOT_POSITIVE, k, pending
        if not ros2_stage(S, X, A, B, Mi, ddq, k, k):
            return SINGULAR, k, pending
        model_input(S, X, 1, 1, k + 1, k)
        _call_aba(rnea, nominal, qm, vm, am, tm)
        stage_torque(S, X, 1, 1, k + 1, k, 1, False)
        if _call_aba(aba, par, q1, q1 + 8 * n, tau2, pddq) == 0:
            return NOT_POSITIVE, k, pending
        bad = ros2_finish(S, X, Mi, ddq, Y, k, k, -1, -1, 0)
        if bad >= 0:
            return bad, k, pending
        pending = store_row(k, every)
    return -1, k1 - 1, pending


#: The RK4 stages as (state: 0 y, 1 y1; reference side: 0 right, 1 left; reference
#: index after the substep's first): the midpoints at +1, the end (left limit) at +2.
RK4_STAGES = ((0, 0, 0), (1, 0, 1), (1, 0, 1), (1, 1, 2))


@jit
def rk4_stage(S, ddq, stage):
    """After ``aba`` at RK4 stage ``stage`` (0-3; its reference in :data:`RK4_STAGES`):
    accumulate and form the next stage's state in y1 (its torque: :func:`stage_torque`).
    After stage 3, y+ (then :func:`check` and :func:`store`)."""
    n = int(S[N])
    h = S[H]
    y = _o(n, _Y)
    y1 = _o(n, _Y1)
    acc = _o(n, _ACC)
    ks = _o(n, _KST)
    ys = y if RK4_STAGES[stage][0] == 0 else y1
    for j in range(n):
        S[ks + j] = S[ys + n + j]
        S[ks + n + j] = ddq[j]
        S[ks + 2 * n + j] = _rate(S, j, n)
    if stage == 0:
        for j in range(3 * n):
            S[acc + j] = S[ks + j]
    elif stage < 3:
        for j in range(3 * n):
            S[acc + j] = S[acc + j] + 2.0 * S[ks + j]
    if stage == 3:
        for j in range(3 * n):
            S[y + j] = S[y + j] + (h / 6.0) * (S[acc + j] + S[ks + j])
        return -1
    scale = 0.5 * h if stage < 2 else h
    for j in range(3 * n):
        S[y1 + j] = S[y + j] + scale * S[ks + j]
    return -1


@jit
def check(S):
    """Divergence check after a full step: -1 or the index of the bad component."""
    return _check(S)


@jit
def control_sample(S, X, i, k, Tc, log, row):
    """A sampled-data control instant at reference index i with noise draw k: the
    command u (logged at ``log[row]``), held from now on, or with a computation delay of
    d = S[DELAY] samples the command of instant row - d (the first one before that: the
    loop ran at rest before t = 0); and x += Tc r (forward Euler: tau_hat[k+1] =
    tau_hat[k] + Tc sigma s[k] for APD-SMC)."""
    n = int(S[N])
    y = _o(n, _Y)
    S[HELD] = 0.0
    _torque(S, X, y, 0, i, k, _o(n, _UH), False, False)
    for j in range(n):
        log[row * n + j] = S[_o(n, _UH) + j]
    d = int(S[DELAY])
    if d > 0:  # the command of d instants ago is the one applied now (the first before)
        late = max(row - d, 0)
        for j in range(n):
            S[_o(n, _UH) + j] = log[late * n + j]
    if S[STATEFUL] != 0.0:
        for j in range(n):
            S[y + 2 * n + j] += Tc * _rate(S, j, n)
    S[HELD] = 1.0
