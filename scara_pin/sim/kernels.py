"""The compiled (numba) parts of the closed-loop step: everything but Pinocchio.

The closed loop (see :mod:`scara_pin.sim.engine`) has the state y = [q, dq, tau_hat]
(3n; tau_hat stays 0 without adaptation) and

    dy/dt = [dq;  ABA(q, dq, u - f(dq));  sigma s],   s = de + lambda e,

with the controller torque u (Eqs. 4.5-4.10) and the friction torque f (Eq. 4.11).
One step calls Pinocchio twice from Python (``computeABADerivatives``, ``aba``),
which write into their own buffers; the kernels here do the rest in place:

- :func:`begin_step`: u and its partials, f and df/d(dq), tau = u - f at stage 1;
- :func:`ros2_stage`: the ROS2 iteration matrix from Pinocchio's A = d ddq/dq,
  B = d ddq/d dq and M^-1, reduced to n x n, factorised (LU with partial pivoting)
  and solved for k1; then the stage-2 state y + h k1 and its torque;
- :func:`ros2_finish`: k2, y+ = y + h (1.5 k1 + 0.5 k2), the divergence check, the
  store, and stage 1 of the next step;
- :func:`ros2_stage_packed`, :func:`ros2_finish_packed`: the same two, for the plain
  loop, with their arrays passed once as a table of addresses (cheaper calls);
- :func:`rk4_stage`: one RK4 stage and the torque of the next;
- :func:`control_sample`: a sampled-data control instant (zero-order hold);
- :func:`model_input` and :func:`stage_torque`: the model-based controllers
  (``pd-gravity``: u = Kp e + Kd de + G(q); ``computed-torque``: u = rnea(q, dq,
  ddq_ref + Kp e + Kd de)), whose model term and its partials come from a third
  Pinocchio call (``computeRNEADerivatives`` or ``rnea``) per stage, copied into S.

ROS2 (Verwer et al., SIAM J. Sci. Comput. 20, 1999), gamma = 1 + 1/sqrt(2), c = gamma h:
W = I - c J,  W k1 = f(t, y) + c f_t,  W k2 = f(t + h, y + h k1) - 2 k1 - c f_t.
With J = [[0, I, 0], [Aq, Av, Ath], [-sigma Lambda, -sigma I, 0]] the system in
k = [kq, kv, kt] reduces to one n x n solve:

    (I - c Av - c^2 Aq + c^2 sigma Ath (I + c Lambda)) kv
        = rv + c Aq rq + c Ath (rt - c sigma Lambda rq),
    kq = rq + c kv,   kt = rt - c sigma (Lambda rq + (I + c Lambda) kv).

All arrays are 1-D: the workspace ``S`` (scalars, gains and buffers at the offsets of
:func:`layout`), the inputs ``X`` (reference table and noise), Pinocchio's row-major
matrices (``Data`` holds them as RowMatrixXs: A[i n + j]) and the output ``Y``
(time-first, 3n per row).
Compiled once and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# ------------------------------------------------------------------ layout of S
# scalar slots
N, SMC, ADAPT, HAS_LIMIT, FRICTION, SMOOTH, HELD, RATES = range(8)
INV_PHI, SIGMA, KC, FC, FS, FT, KB, EPS, NOISY, LIMIT, NOISE_OFF, NT, BAD, C, H = range(8, 23)
#: MODEL: 0 none, 1 PD + G(q) (pd-gravity), 2 computed torque (rnea of the nominal model)
MODEL = 23
HEADER = 32
# vector slots, in units of n from HEADER: name -> (index, length in n)
_VECTORS = (("kp", 1), ("kd", 1), ("ks", 1), ("lam", 1), ("ks_lam_phi", 1), ("ks_phi", 1),
            ("lim", 1), ("y", 3), ("y1", 3), ("tau", 1), ("tau2", 1), ("k1", 3), ("cft", 3),
            ("acc", 3), ("kst", 3), ("du_de", 1), ("du_dde", 1), ("du_dth", 1), ("df", 1),
            ("u_held", 1), ("rhs", 1), ("piv", 1), ("tmp", 1), ("qm", 1), ("vm", 1),
            ("am", 1), ("tm", 1), ("free", 1))
#: n x n matrices after the vectors: the LU, the model term's partials (from Pinocchio's
#: RNEA derivatives: dtau/dq, dtau/dv, M) and the closed-loop blocks Aq, Av
MATRICES = ("lu", "dtq", "dtv", "cm", "aq", "av")
SLOTS: dict[str, tuple[int, int]] = {}
_at = 0
for _name, _len in _VECTORS:
    SLOTS[_name] = (_at, _len)
    _at += _len
VECTOR_UNITS = _at  # then the n x n LU


def layout(n: int) -> dict[str, slice]:
    """Slices of the workspace S for ``n`` joints (Python side: views, sizes)."""
    out = {name: slice(HEADER + at * n, HEADER + (at + ln) * n)
           for name, (at, ln) in SLOTS.items()}
    for k, name in enumerate(MATRICES):
        m0 = HEADER + VECTOR_UNITS * n + k * n * n
        out[name] = slice(m0, m0 + n * n)
    return out


def workspace_size(n: int) -> int:
    return HEADER + VECTOR_UNITS * n + len(MATRICES) * n * n


_O = {name: at for name, (at, _) in SLOTS.items()}
_KP, _KD, _KS, _LAM, _KLP, _KSP, _LIM = (_O[k] for k in ("kp", "kd", "ks", "lam", "ks_lam_phi",
                                                          "ks_phi", "lim"))
_Y, _Y1, _TAU, _TAU2, _K1, _CFT = (_O[k] for k in ("y", "y1", "tau", "tau2", "k1", "cft"))
_ACC, _KST, _DUE, _DUDE, _DUTH, _DF = (_O[k] for k in ("acc", "kst", "du_de", "du_dde",
                                                       "du_dth", "df"))
_UH, _RHS, _PIV, _TMP = (_O[k] for k in ("u_held", "rhs", "piv", "tmp"))
_QM, _VM, _AM, _TM, _FREE = (_O[k] for k in ("qm", "vm", "am", "tm", "free"))

jit = numba.njit(cache=True, nogil=True)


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
    if S[NOISY] == 0.0:
        return 0.0
    return X[int(S[NOISE_OFF]) + (k * 2 + which) * n + j]


@jit
def _friction(S, v):
    """(f, df/dv) of one joint (Eq. 4.11; published or dissipative sign)."""
    if S[FRICTION] == 0.0:
        return 0.0, 0.0
    kc, fc, fs, ft, kb = S[KC], S[FC], S[FS], S[FT], S[KB]
    x = v * (1.0 / ft)
    ex = math.exp(-(x * x))
    kcg = kc * fc + (kc * (fs - fc)) * ex
    if S[SMOOTH] == 0.0:
        sig = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    else:
        sig = math.tanh(v * (1.0 / S[EPS]))
    f = kcg * sig + kb * v
    df = ((kc * (fs - fc) * -2.0 / ft) * x * ex) * sig + kb
    if S[SMOOTH] != 0.0:
        df += kcg * (1.0 - sig * sig) * (1.0 / S[EPS])
    return f, df


@jit
def _torque(S, X, ys, side, i, k, out, partials, friction=True):
    """tau = u - f at the state S[ys:ys+3n] and reference (side, i); noise of step k
    (u alone without ``friction``), into S[out:out+n].

    With ``partials`` also stores du/de, du/d(de), du/d(tau_hat) and df/d(dq).
    Under sampled-data control (HELD) u is the held torque and its partials are 0.
    """
    n = int(S[N])
    held = S[HELD] != 0.0
    for j in range(n):
        q = S[ys + j]
        v = S[ys + n + j]
        f, df = _friction(S, v)
        if held:
            u = S[_o(n, _UH) + j]
            due = 0.0
            dude = 0.0
            duth = 0.0
            if partials:
                S[_o(n, _FREE) + j] = 0.0
        else:
            e = (_ref(X, side, i, 0, j, n) - q) - _noise(S, X, k, 0, j, n)
            de = (_ref(X, side, i, 1, j, n) - v) - _noise(S, X, k, 1, j, n)
            kp = S[_o(n, _KP) + j]
            kd = S[_o(n, _KD) + j]
            if S[MODEL] == 2.0:  # computed torque: the PD acts through M, in tm
                u = S[_o(n, _TM) + j]
                due = 0.0
                dude = 0.0
            else:
                u = kp * e + kd * de
                due = kp
                dude = kd
                if S[MODEL] == 1.0:  # PD + G(q)
                    u += S[_o(n, _TM) + j]
            if S[SMC] != 0.0:
                z = (de + S[_o(n, _LAM) + j] * e) * S[INV_PHI]
                sat = min(max(z, -1.0), 1.0)
                u += S[_o(n, _KS) + j] * sat
                if sat == z:
                    due = due + S[_o(n, _KLP) + j]
                    dude = dude + S[_o(n, _KSP) + j]
            duth = 0.0
            if S[ADAPT] != 0.0:
                u += S[ys + 2 * n + j]
                duth = 1.0
            free = 1.0
            if S[HAS_LIMIT] != 0.0:
                lim = S[_o(n, _LIM) + j]
                free = 1.0 if abs(u) < lim else 0.0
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


@jit
def _adaptation(S, X, ys, side, i, k, j, n):
    """sigma s of joint j at the state S[ys:] (0 without adaptation or when held)."""
    if S[ADAPT] == 0.0 or S[HELD] != 0.0:
        return 0.0
    e = (_ref(X, side, i, 0, j, n) - S[ys + j]) - _noise(S, X, k, 0, j, n)
    de = (_ref(X, side, i, 1, j, n) - S[ys + n + j]) - _noise(S, X, k, 1, j, n)
    return S[SIGMA] * (de + S[_o(n, _LAM) + j] * e)


@jit
def begin_step(S, X, i, k):
    """Stage 1 of a step at reference index i (right limit), noise index k: tau and the
    partials, from the state y."""
    n = int(S[N])
    _torque(S, X, _o(n, _Y), 0, i, k, _o(n, _TAU), True)


@jit
def model_input(S, X, sel, side, i, k):
    """The nominal model's input at the state y (sel 0) or y1 (sel 1), as measured (with
    the noise of step k): q_m = q + n_q, and for computed torque v_m = dq + n_dq and
    a_m = ddq_ref + Kp e + Kd de (reference index i, side); v_m = a_m = 0 for PD + G."""
    n = int(S[N])
    ys = _o(n, _Y) if sel == 0 else _o(n, _Y1)
    for j in range(n):
        S[_o(n, _QM) + j] = S[ys + j] + _noise(S, X, k, 0, j, n)
        if S[MODEL] == 2.0:
            S[_o(n, _VM) + j] = S[ys + n + j] + _noise(S, X, k, 1, j, n)
            e = (_ref(X, side, i, 0, j, n) - S[ys + j]) - _noise(S, X, k, 0, j, n)
            de = (_ref(X, side, i, 1, j, n) - S[ys + n + j]) - _noise(S, X, k, 1, j, n)
            S[_o(n, _AM) + j] = (_ref(X, side, i, 3, j, n) + S[_o(n, _KP) + j] * e
                                 + S[_o(n, _KD) + j] * de)
        else:
            S[_o(n, _VM) + j] = 0.0
            S[_o(n, _AM) + j] = 0.0


@jit
def stage_torque(S, X, sel, side, i, k, out, partials):
    """tau = u - f at y (sel 0) or y1 (sel 1) into tau (out 0) or tau2 (out 1): the
    torque of a stage of a model-based controller, after its model term is in tm."""
    n = int(S[N])
    ys = _o(n, _Y) if sel == 0 else _o(n, _Y1)
    _torque(S, X, ys, side, i, k, _o(n, _TAU) if out == 0 else _o(n, _TAU2), partials)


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
def _reduced_solve(S, Mi, n, c, sigma, rq0, rv0, rt0, out):
    """Solve W k = r for the 3n-vector r at S[rq0], S[rv0], S[rt0] (see module doc),
    with the factorised reduced matrix; k into S[out:out+3n]."""
    rhs = _o(n, _RHS)
    lam = _o(n, _LAM)
    adaptive = S[ADAPT] != 0.0 and S[HELD] == 0.0
    aqs = _mat(n, 4)
    for r in range(n):
        acc = S[rv0 + r]
        for m in range(n):
            acc += c * S[aqs + r * n + m] * S[rq0 + m]
            if adaptive:
                ath = Mi[r * n + m] * S[_o(n, _DUTH) + m]
                acc += c * ath * (S[rt0 + m] - c * sigma * S[lam + m] * S[rq0 + m])
        S[rhs + r] = acc
    _lu_solve(S, n, rhs)
    for j in range(n):
        kv = S[rhs + j]
        S[out + n + j] = kv
        S[out + j] = S[rq0 + j] + c * kv
        if adaptive:
            lj = S[lam + j]
            S[out + 2 * n + j] = S[rt0 + j] - c * sigma * (lj * S[rq0 + j] + (1.0 + c * lj) * kv)
        else:
            S[out + 2 * n + j] = 0.0


@jit
def ros2_stage(S, X, A, B, Mi, ddq, i, k):
    """After ``computeABADerivatives`` at stage 1: factorise, k1, the stage-2 state and
    its torque (reference index i + 1, left limit). False if W is singular."""
    n = int(S[N])
    c = S[C]
    h = S[H]
    sigma = S[SIGMA]
    adaptive = S[ADAPT] != 0.0 and S[HELD] == 0.0
    lu = _mat(n, 0)
    lam = _o(n, _LAM)
    y = _o(n, _Y)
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
                        pq -= S[cm + m2 * n + m] * S[_o(n, _KP) + m]
                        pv -= S[cm + m2 * n + m] * S[_o(n, _KD) + m]
                    w_ = Mi[r * n + m2] * S[free + m2]
                    aq += w_ * pq
                    av += w_ * pv
            S[aqs + r * n + m] = aq
            S[avs + r * n + m] = av
            w = -c * av - c * c * aq
            if adaptive:
                ath = Mi[r * n + m] * S[_o(n, _DUTH) + m]
                w += c * c * sigma * ath * (1.0 + c * S[lam + m])
            if r == m:
                w += 1.0
            S[lu + r * n + m] = w
    if not _factor(S, n):
        return False
    # r1 = f(t, y) + c f_t  into acc (q, v, t blocks)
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
                if model == 2.0:  # the PD of computed torque acts through M
                    acc_m = 0.0
                    for m2 in range(n):
                        acc_m += S[cm + m * n + m2] * (
                            S[_o(n, _KP) + m2] * _ref(X, 0, i, 2, m2, n)
                            + S[_o(n, _KD) + m2] * _ref(X, 0, i, 3, m2, n))
                    ftv += Mi[j * n + m] * S[free + m] * acc_m
            S[cft + n + j] = c * ftv
            if adaptive:
                S[cft + 2 * n + j] = c * (sigma * (_ref(X, 0, i, 3, j, n)
                                                   + S[lam + j] * _ref(X, 0, i, 2, j, n)))
            else:
                S[cft + 2 * n + j] = 0.0
        else:
            S[cft + n + j] = 0.0
            S[cft + 2 * n + j] = 0.0
    for j in range(n):
        S[acc + j] = S[y + n + j]
        S[acc + n + j] = ddq[j] + S[cft + n + j]
        S[acc + 2 * n + j] = _adaptation(S, X, y, 0, i, k, j, n) + S[cft + 2 * n + j]
    k1 = _o(n, _K1)
    _reduced_solve(S, Mi, n, c, sigma, acc, acc + n, acc + 2 * n, k1)
    y1 = _o(n, _Y1)
    for j in range(3 * n):
        S[y1 + j] = S[y + j] + h * S[k1 + j]
    if model == 0.0 or S[HELD] != 0.0:  # a model-based torque needs Pinocchio first
        _torque(S, X, y1, 1, i + 1, k, _o(n, _TAU2), False)
    return True


@jit
def _check_store(S, Y, row):
    """Divergence check of y (returns the bad component or -1) and the store."""
    n = int(S[N])
    y = _o(n, _Y)
    limit = S[LIMIT]
    ny = 3 * n
    for j in range(ny):
        v = S[y + j]
        if not math.isfinite(v) or abs(v) > limit:
            S[BAD] = j
            return j
    if row >= 0:
        for j in range(ny):
            Y[row * ny + j] = S[y + j]
    return -1


@jit
def ros2_finish(S, X, Mi, ddq2, Y, i, k, row, next_i, next_k):
    """After ``aba`` at stage 2: k2, the new state, the divergence check, the store
    (row >= 0) and stage 1 of the next step (next_i >= 0). Returns -1, or the index of
    the state component that diverged."""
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
        S[acc + 2 * n + j] = (_adaptation(S, X, y1, 1, i + 1, k, j, n)
                              - 2.0 * S[k1 + 2 * n + j] - S[cft + 2 * n + j])
    kst = _o(n, _KST)
    _reduced_solve(S, Mi, n, c, S[SIGMA], acc, acc + n, acc + 2 * n, kst)
    for j in range(3 * n):
        S[y + j] = S[y + j] + h * (1.5 * S[k1 + j] + 0.5 * S[kst + j])
    bad = _check_store(S, Y, row)
    if bad >= 0:
        return bad
    if next_i >= 0 and S[MODEL] == 0.0:
        _torque(S, X, y, 0, next_i, next_k, _o(n, _TAU), True)
    return -1


# ------------------------------------------------ the plain ROS2 loop, packed
# A numba call costs about 0.15 us per array argument to type and unbox. The plain
# continuous-control ROS2 loop, the hot path of every study run and sweep, passes its six
# arrays once, as addresses in an int64 table P, and each step makes two calls with three
# arguments. P = [store_every, 0, then (address, length) of X, A, B, Mi, ddq, Y]: the
# caller keeps those arrays alive and unmoved while P is used (see :func:`pointer_table`).
PACKED_ARRAYS = ("X", "A", "B", "Mi", "ddq", "Y")


@intrinsic
def _void_pointer(typingctx, address):
    """An int64 address as a void pointer (for numba.carray)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(address), codegen


@jit
def _packed(P, j):
    """The j-th array of the table P (in the order of PACKED_ARRAYS), as a float64 view."""
    return numba.carray(_void_pointer(P[2 + 2 * j]), (P[3 + 2 * j],), dtype=np.float64)


def pointer_table(store_every: int, arrays: dict[str, np.ndarray]) -> np.ndarray:
    """The table P of :func:`ros2_stage_packed`: C-contiguous float64 arrays only."""
    P = np.zeros(2 + 2 * len(PACKED_ARRAYS), dtype=np.int64)
    P[0] = store_every
    for j, name in enumerate(PACKED_ARRAYS):
        a = arrays[name]
        if a.dtype != np.float64 or a.ndim != 1 or not a.flags.c_contiguous:
            raise TypeError(f"{name} must be a 1-D C-contiguous float64 array")
        P[2 + 2 * j], P[3 + 2 * j] = a.ctypes.data, a.size
    return P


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
def ros2_stage_packed(S, P, k):
    """:func:`ros2_stage` of step k of the plain loop (reference index k)."""
    return ros2_stage(S, _packed(P, 0), _packed(P, 1), _packed(P, 2), _packed(P, 3),
                      _packed(P, 4), k, k)


@jit
def ros2_finish_packed(S, P, k):
    """:func:`ros2_finish` of step k of the plain loop: stores every P[0]-th state, and
    begins step k + 1."""
    every = P[0]
    row = (k + 1) // every if (k + 1) % every == 0 else -1
    return ros2_finish(S, _packed(P, 0), _packed(P, 3), _packed(P, 4), _packed(P, 5), k, k,
                       row, k + 1, k + 1)


@jit
def rk4_stage(S, X, ddq, stage, i, k, Y, row):
    """After ``aba`` at RK4 stage ``stage`` (0-3) of the substep whose reference index is
    i (2 per substep: i, i + 1 at the midpoint, i + 2 at the end, left limit): accumulate,
    form the next stage's state in y1 and its torque in tau. After stage 3, y+ (the
    divergence check and the store at ``row`` >= 0 follow with :func:`rk4_close`)."""
    n = int(S[N])
    h = S[H]
    y = _o(n, _Y)
    y1 = _o(n, _Y1)
    acc = _o(n, _ACC)
    ks = _o(n, _KST)
    ys = y if stage == 0 else y1
    side = 1 if stage == 3 else 0
    iref = i if stage == 0 else (i + 1 if stage < 3 else i + 2)
    for j in range(n):
        S[ks + j] = S[ys + n + j]
        S[ks + n + j] = ddq[j]
        S[ks + 2 * n + j] = _adaptation(S, X, ys, side, iref, k, j, n)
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
    nxt = i + 1 if stage < 2 else i + 2
    if S[MODEL] == 0.0:  # a model-based torque needs Pinocchio first (stage_torque)
        _torque(S, X, y1, 1 if stage == 2 else 0, nxt, k, _o(n, _TAU), False)
    return -1


@jit
def rk4_begin(S, X, i, k):
    """Torque of RK4 stage 0 at the state y (reference index i, right limit)."""
    n = int(S[N])
    _torque(S, X, _o(n, _Y), 0, i, k, _o(n, _TAU), False)


@jit
def check_store(S, Y, row):
    """Divergence check and store after a full step (RK4); -1 or the bad component."""
    return _check_store(S, Y, row)


@jit
def control_sample(S, X, i, k, Tc, log, row):
    """A sampled-data control instant at reference index i with noise sample k: the
    held torque u (logged at ``log[row]``) and tau_hat += Tc sigma s (forward Euler)."""
    n = int(S[N])
    y = _o(n, _Y)
    S[HELD] = 0.0
    _torque(S, X, y, 0, i, k, _o(n, _UH), False, False)
    for j in range(n):
        log[row * n + j] = S[_o(n, _UH) + j]
    if S[ADAPT] != 0.0:
        for j in range(n):
            S[y + 2 * n + j] += Tc * _adaptation(S, X, y, 0, i, k, j, n)
    S[HELD] = 1.0
