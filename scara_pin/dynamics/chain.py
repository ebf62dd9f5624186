"""Pinocchio's model, compiled: RNEA, CRBA, ABA and their derivatives in numba.

A robot whose joints each have one degree of freedom (revolute or prismatic, about any
fixed axis: Pinocchio's RX/RY/RZ/PX/PY/PZ and their unaligned forms) is encoded from
its Pinocchio ``Model`` (joint placements, merged link inertias, armature, gravity) into
flat arrays, and its dynamics are evaluated by compiled code in the world frame, so that
the simulation step needs no call into Python. Every function here is checked against
Pinocchio's own (``rnea``, ``crba``, ``aba``, ``computeRNEADerivatives``,
``computeABADerivatives``) to round-off in ``tests/test_chain.py``, and
:mod:`scara_pin.dynamics.codegen` checks the code it generates from them whenever a plant is built.

Spatial algebra at the world origin, Pinocchio's order: a motion is (v, w) (linear,
angular), a force (f, n). For a motion m = (v, w)::

    m x m2  = (w x v2 + v x w2, w x w2),      m x* f = (w x f, w x n + v x f);

a body's inertia is (m, m c, I_o) (mass, first moment, rotational inertia about the
origin), I (v, w) = (m v - m c x w, I_o w + m c x v).

RNEA (Featherstone, Rigid Body Dynamics Algorithms, 2008, sec. 5.3, in the world frame)::

    v_i = v_p + S_i dq_i,   a_i = a_p + S_i ddq_i + v_i x S_i dq_i,   a_root = (-g, 0),
    f_i = I_i a_i + v_i x* I_i v_i,   F_i = f_i + sum of the children's F,
    tau_i = S_i . F_i + armature_i ddq_i.

Its derivatives follow from the rigid motion of the subtree of joint j when q_j moves
(dS_k/dq_j = S_j x S_k, Carpentier and Mansard, RSS 2018); written out below.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
import pinocchio as pin

from ..core.errors import ScaraPinError

#: Compiled by numba; loaded a second time as plain Python (the module name ends in
#: ``_symbolic``), the same functions run on :mod:`scara_pin.dynamics.codegen`'s symbols.
_jit = ((lambda f: f) if __name__.endswith("_symbolic")
        else numba.njit(cache=True, nogil=True, fastmath=True))

#: Pinocchio joint types with one degree of freedom: (kind, axis), kind 0 revolute,
#: 1 prismatic; an unaligned joint's axis is read from the joint.
_JOINTS = {"JointModelRX": (0, (1.0, 0.0, 0.0)), "JointModelRY": (0, (0.0, 1.0, 0.0)),
           "JointModelRZ": (0, (0.0, 0.0, 1.0)), "JointModelPX": (1, (1.0, 0.0, 0.0)),
           "JointModelPY": (1, (0.0, 1.0, 0.0)), "JointModelPZ": (1, (0.0, 0.0, 1.0)),
           "JointModelRevoluteUnaligned": (0, None),
           "JointModelPrismaticUnaligned": (1, None)}

# The model array: per joint a row of _ROW numbers.
_KIND, _PARENT, _AXIS, _ROT, _POS, _MASS, _COM, _INERTIA, _ARMATURE = (
    0, 1, 2, 5, 14, 17, 18, 21, 30)
_ROW = 31


class Chain(NamedTuple):
    """A Pinocchio model encoded for the compiled functions: ``rows`` (n, 31) per joint
    (kind, parent, axis, placement rotation and translation, mass, centre of mass, 3x3
    inertia at the centre of mass, armature; parents come first) and ``gravity`` (3,)
    [m/s^2]."""

    rows: np.ndarray
    gravity: np.ndarray


def unsupported(model: pin.Model) -> str | None:
    """Why ``model`` cannot be compiled (a joint's type or a shape), or None."""
    if model.nq != model.nv or model.nv != model.njoints - 1:
        return "a joint with more than one coordinate"
    for i in range(1, model.njoints):
        name = model.joints[i].shortname()
        if name not in _JOINTS:
            return f"joint {model.names[i]!r} is a {name}"
        if model.joints[i].idx_v != i - 1:
            return "joints out of order"
    return None


def encode(model: pin.Model) -> Chain:
    """The :class:`Chain` of a Pinocchio model; raises ScaraPinError when
    :func:`unsupported` names a reason."""
    why = unsupported(model)
    if why is not None:
        raise ScaraPinError(f"this model cannot be compiled: {why}")
    n = model.nv
    rows = np.zeros((n, _ROW))
    for i in range(1, model.njoints):
        r = rows[i - 1]
        joint = model.joints[i]
        kind, axis = _JOINTS[joint.shortname()]
        if axis is None:
            axis = np.asarray(joint.extract().axis, dtype=float)
        r[_KIND] = kind
        r[_PARENT] = model.parents[i] - 1
        r[_AXIS:_AXIS + 3] = axis
        placement = model.jointPlacements[i]
        r[_ROT:_ROT + 9] = placement.rotation.reshape(-1)
        r[_POS:_POS + 3] = placement.translation
        inertia = model.inertias[i]
        r[_MASS] = inertia.mass
        r[_COM:_COM + 3] = inertia.lever
        r[_INERTIA:_INERTIA + 9] = inertia.inertia.reshape(-1)
        r[_ARMATURE] = model.armature[i - 1]
    return Chain(rows, np.array(model.gravity.linear, dtype=float))


# ------------------------------------------------------------------ spatial algebra
@_jit
def _cross3(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@_jit
def _mcross(m, x):
    """m x x for motions m and x (6-tuples)."""
    a = _cross3(m[3], m[4], m[5], x[0], x[1], x[2])
    b = _cross3(m[0], m[1], m[2], x[3], x[4], x[5])
    c = _cross3(m[3], m[4], m[5], x[3], x[4], x[5])
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], c[0], c[1], c[2])


@_jit
def _fcross(m, f):
    """m x* f for a motion m and a force f."""
    a = _cross3(m[3], m[4], m[5], f[0], f[1], f[2])
    b = _cross3(m[3], m[4], m[5], f[3], f[4], f[5])
    c = _cross3(m[0], m[1], m[2], f[0], f[1], f[2])
    return (a[0], a[1], a[2], b[0] + c[0], b[1] + c[1], b[2] + c[2])


@_jit
def _apply(I, i, m):
    """I_i m: the inertia of row i of I (n, 13: m, m c, I_o) applied to the motion m."""
    mass = I[i, 0]
    c0, c1, c2 = I[i, 1], I[i, 2], I[i, 3]
    cw = _cross3(c0, c1, c2, m[3], m[4], m[5])
    cv = _cross3(c0, c1, c2, m[0], m[1], m[2])
    return (mass * m[0] - cw[0], mass * m[1] - cw[1], mass * m[2] - cw[2],
            I[i, 4] * m[3] + I[i, 5] * m[4] + I[i, 6] * m[5] + cv[0],
            I[i, 7] * m[3] + I[i, 8] * m[4] + I[i, 9] * m[5] + cv[1],
            I[i, 10] * m[3] + I[i, 11] * m[4] + I[i, 12] * m[5] + cv[2])


@_jit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5])


@_jit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3], a[4] - b[4], a[5] - b[5])


@_jit
def _scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s, a[3] * s, a[4] * s, a[5] * s)


@_jit
def _dot(a, b):
    return (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]
            + a[5] * b[5])


@_jit
def _get(A, i):
    return (A[i, 0], A[i, 1], A[i, 2], A[i, 3], A[i, 4], A[i, 5])


@_jit
def _put(A, i, x):
    for c in range(6):
        A[i, c] = x[c]


_ZERO6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# ------------------------------------------------------------------ kinematics
@_jit
def _kinematics(rows, q, R, p, S, I):
    """World placements (R (n, 3, 3), p (n, 3)) of the joint frames at q, the motion
    subspaces S (n, 6) and the link inertias at the world origin I (n, 13)."""
    n = rows.shape[0]
    for i in range(n):
        par = int(rows[i, _PARENT])
        # the parent's placement times the joint placement
        for r in range(3):
            if par < 0:
                base = rows[i, _POS + r]
            else:
                base = p[par, r]
                for c in range(3):
                    base += R[par, r, c] * rows[i, _POS + c]
            p[i, r] = base
            for c in range(3):
                if par < 0:
                    R[i, r, c] = rows[i, _ROT + 3 * r + c]
                else:
                    s = 0.0
                    for m in range(3):
                        s += R[par, r, m] * rows[i, _ROT + 3 * m + c]
                    R[i, r, c] = s
        ax0, ax1, ax2 = rows[i, _AXIS], rows[i, _AXIS + 1], rows[i, _AXIS + 2]
        # the axis in the world (the joint's motion leaves it fixed)
        a0 = R[i, 0, 0] * ax0 + R[i, 0, 1] * ax1 + R[i, 0, 2] * ax2
        a1 = R[i, 1, 0] * ax0 + R[i, 1, 1] * ax1 + R[i, 1, 2] * ax2
        a2 = R[i, 2, 0] * ax0 + R[i, 2, 1] * ax1 + R[i, 2, 2] * ax2
        if rows[i, _KIND] == 0.0:  # revolute: R <- R Rot(axis, q) (Rodrigues)
            ct, st = np.cos(q[i]), np.sin(q[i])
            vt = 1.0 - ct
            t00, t11, t22 = ct + ax0 * ax0 * vt, ct + ax1 * ax1 * vt, ct + ax2 * ax2 * vt
            t01, t10 = ax0 * ax1 * vt - ax2 * st, ax0 * ax1 * vt + ax2 * st
            t02, t20 = ax0 * ax2 * vt + ax1 * st, ax0 * ax2 * vt - ax1 * st
            t12, t21 = ax1 * ax2 * vt - ax0 * st, ax1 * ax2 * vt + ax0 * st
            for r in range(3):
                r0, r1, r2 = R[i, r, 0], R[i, r, 1], R[i, r, 2]
                R[i, r, 0] = r0 * t00 + r1 * t10 + r2 * t20
                R[i, r, 1] = r0 * t01 + r1 * t11 + r2 * t21
                R[i, r, 2] = r0 * t02 + r1 * t12 + r2 * t22
            lin = _cross3(p[i, 0], p[i, 1], p[i, 2], a0, a1, a2)
            S[i, 0], S[i, 1], S[i, 2] = lin[0], lin[1], lin[2]
            S[i, 3], S[i, 4], S[i, 5] = a0, a1, a2
        else:  # prismatic: the frame slides q along the axis
            p[i, 0] += a0 * q[i]
            p[i, 1] += a1 * q[i]
            p[i, 2] += a2 * q[i]
            S[i, 0], S[i, 1], S[i, 2] = a0, a1, a2
            S[i, 3], S[i, 4], S[i, 5] = 0.0, 0.0, 0.0
        # the link inertia at the world origin: m, m c, I_o = R I_c R^T - m [c]x^2
        mass = rows[i, _MASS]
        c0, c1, c2 = p[i, 0], p[i, 1], p[i, 2]
        for k in range(3):
            c0 += R[i, 0, k] * rows[i, _COM + k]
            c1 += R[i, 1, k] * rows[i, _COM + k]
            c2 += R[i, 2, k] * rows[i, _COM + k]
        I[i, 0] = mass
        I[i, 1], I[i, 2], I[i, 3] = mass * c0, mass * c1, mass * c2
        cc = c0 * c0 + c1 * c1 + c2 * c2
        cv = (c0, c1, c2)
        for r in range(3):
            for k in range(3):
                s = 0.0
                for a in range(3):
                    t = (rows[i, _INERTIA + 3 * a] * R[i, k, 0]
                         + rows[i, _INERTIA + 3 * a + 1] * R[i, k, 1]
                         + rows[i, _INERTIA + 3 * a + 2] * R[i, k, 2])
                    s += R[i, r, a] * t
                s += mass * ((cc if r == k else 0.0) - cv[r] * cv[k])
                I[i, 4 + 3 * r + k] = s


class _Work(NamedTuple):
    R: np.ndarray
    p: np.ndarray
    S: np.ndarray
    I: np.ndarray
    V: np.ndarray
    Acc: np.ndarray
    H: np.ndarray
    F: np.ndarray
    E: np.ndarray
    Ic: np.ndarray
    M: np.ndarray
    L: np.ndarray
    b: np.ndarray
    piv: np.ndarray


def workspace(n: int, dtype=float) -> _Work:
    """The scratch arrays of the functions here for an n-joint chain (``dtype`` object:
    for symbols)."""
    shapes = ((n, 3, 3), (n, 3), (n, 6), (n, 13), (n, 6), (n, 6), (n, 6), (n, 6), (n, 6),
              (n, 13), (n, n), (n, n), (n,), (n,))
    return _Work(*(np.full(shape, 0.0, dtype=dtype) for shape in shapes))


# ------------------------------------------------------------------ dynamics
@_jit
def _parent_motion(rows, gravity, i, V, Acc):
    """The velocity and acceleration of joint i's parent (the root: at rest, (-g, 0))."""
    par = int(rows[i, _PARENT])
    if par < 0:
        return _ZERO6, (-gravity[0], -gravity[1], -gravity[2], 0.0, 0.0, 0.0)
    return _get(V, par), _get(Acc, par)


@_jit
def _forward_pass(rows, gravity, dq, ddq, S, I, V, Acc, H, F):
    """Velocities V, accelerations Acc, momenta H = I V and the subtree forces F."""
    n = rows.shape[0]
    for i in range(n):
        Si = _get(S, i)
        vp, ap = _parent_motion(rows, gravity, i, V, Acc)
        vi = _add(vp, _scale(Si, dq[i]))
        ai = _add(ap, _add(_scale(Si, ddq[i]), _scale(_mcross(vi, Si), dq[i])))
        hi = _apply(I, i, vi)
        _put(V, i, vi)
        _put(Acc, i, ai)
        _put(H, i, hi)
        _put(F, i, _add(_apply(I, i, ai), _fcross(vi, hi)))
    for i in range(n - 1, -1, -1):  # children have larger indices
        par = int(rows[i, _PARENT])
        if par >= 0:
            _put(F, par, _add(_get(F, par), _get(F, i)))


@_jit
def _crba(rows, S, I, Ic, M):
    """M (n, n) from the composite inertias Ic (written: each link's I accumulated into
    its ancestors)."""
    n = rows.shape[0]
    for i in range(n):
        for c in range(13):
            Ic[i, c] = I[i, c]
    I = Ic
    for i in range(n - 1, -1, -1):
        par = int(rows[i, _PARENT])
        if par >= 0:
            for c in range(13):
                I[par, c] += I[i, c]
    for j in range(n):
        Fj = _apply(I, j, _get(S, j))
        M[j, j] = _dot(_get(S, j), Fj) + rows[j, _ARMATURE]
        k = int(rows[j, _PARENT])
        while k >= 0:
            M[k, j] = M[j, k] = _dot(_get(S, k), Fj)
            k = int(rows[k, _PARENT])


@_jit
def _id_partials(rows, gravity, S, I, V, Acc, H, F, E, dtdq, dtdv):
    """d tau/dq and d tau/d dq (n, n) at the state of the last forward pass. E is
    scratch. For q_j (Carpentier and Mansard 2018, world frame), with p the parent of j,
    w = S_j x v_p and c = S_j x a_p: the subtree of j moves rigidly, so each of its
    quantities X changes by S_j x X, except dv_k = S_j x v_k - w and
    da_k = S_j x a_k - c - w x (v_k - v_p); the rigid parts cancel in tau_k = S_k . F_k,
    leaving tau_k' = S_k . E_k with E_k the subtree sum of the residual forces
    I_k da_k' - w x* h_k - v_k x* I_k w. For dq_j: dv_k = S_j and da_k = S_j x v_k - 2 w
    in the subtree."""
    n = rows.shape[0]
    for j in range(n):
        Sj = _get(S, j)
        vp, ap = _parent_motion(rows, gravity, j, V, Acc)
        w = _mcross(Sj, vp)
        cj = _mcross(Sj, ap)
        for k in range(n):  # a joint on another branch: no effect
            dtdq[k, j] = 0.0
            dtdv[k, j] = 0.0
        # --- q_j: the subtree of j moves rigidly; the residual forces, summed below
        for k in range(n - 1, j - 1, -1):
            E[k, :] = 0.0
            if _below(rows, j, k):
                vk = _get(V, k)
                da = _sub(_scale(cj, -1.0), _mcross(w, _sub(vk, vp)))
                _put(E, k, _sub(_sub(_apply(I, k, da), _fcross(w, _get(H, k))),
                                _fcross(vk, _apply(I, k, w))))
        _sum_up_subtree(rows, j, E)
        _columns(rows, S, E, j, _add(_fcross(Sj, _get(F, j)), _get(E, j)), dtdq)
        # --- dq_j: v_k moves by S_j, a_k by S_j x v_k - 2 w, in the subtree
        for k in range(n - 1, j - 1, -1):
            E[k, :] = 0.0
            if _below(rows, j, k):
                vk = _get(V, k)
                da = _sub(_mcross(Sj, vk), _scale(w, 2.0))
                _put(E, k, _add(_add(_apply(I, k, da), _fcross(Sj, _get(H, k))),
                                _fcross(vk, _apply(I, k, Sj))))
        _sum_up_subtree(rows, j, E)
        _columns(rows, S, E, j, _get(E, j), dtdv)


@_jit
def _sum_up_subtree(rows, j, E):
    """E_k <- the sum of E over the subtree of k, for every k in the subtree of j."""
    for k in range(rows.shape[0] - 1, j, -1):
        if _below(rows, j, k):
            kp = int(rows[k, _PARENT])
            _put(E, kp, _add(_get(E, kp), _get(E, k)))


@_jit
def _columns(rows, S, E, j, above, out):
    """Column j of ``out``: S_k . E_k in the subtree of j, S_k . ``above`` at its
    ancestors (the force the subtree passes up)."""
    for k in range(j, rows.shape[0]):
        if _below(rows, j, k):
            out[k, j] = _dot(_get(S, k), _get(E, k))
    k = int(rows[j, _PARENT])
    while k >= 0:
        out[k, j] = _dot(_get(S, k), above)
        k = int(rows[k, _PARENT])


@_jit
def _below(rows, j, k):
    """k is j or a descendant of j."""
    while k > j:
        k = int(rows[k, _PARENT])
    return k == j




# ------------------------------------------------------------------ solves
@_jit
def _cholesky(M, L, piv):
    """L (lower) with M = L L^T, and the pivots (positive iff M is positive definite)
    into piv; no branch on values (so that it can be traced)."""
    n = M.shape[0]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s = s - L[j, k] * L[j, k]
        piv[j] = s
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s = s - L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]


@_jit
def _cholesky_solve(L, b, x):
    """x = (L L^T)^-1 b (x may be b)."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s = s - L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s = s - L[k, i] * x[k]
        x[i] = s / L[i, i]


@_jit
def _cholesky_inverse(L, Mi):
    """Mi = (L L^T)^-1 (L is overwritten by L^-1)."""
    n = L.shape[0]
    for j in range(n):
        L[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s = s - L[i, k] * L[k, j]
            L[i, j] = s / L[i, i]
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for k in range(j, n):
                s = s + L[k, i] * L[k, j]
            Mi[i, j] = s
            Mi[j, i] = s


@_jit
def _positive(piv):
    for s in piv:
        if not s > 0.0:
            return False
    return True


# ------------------------------------------------------------------ the algorithms
@_jit
def _bias_and_inertia(chain, W, q, dq, tau):
    """W.b = tau - (C dq + G) and W.M = M(q), with the kinematics at q in W."""
    rows = chain.rows
    n = rows.shape[0]
    _kinematics(rows, q, W.R, W.p, W.S, W.I)
    for i in range(n):
        W.b[i] = 0.0
    _forward_pass(rows, chain.gravity, dq, W.b, W.S, W.I, W.V, W.Acc, W.H, W.F)
    for i in range(n):
        W.b[i] = tau[i] - _dot(_get(W.S, i), _get(W.F, i))
    _crba(rows, W.S, W.I, W.Ic, W.M)


@_jit
def aba_terms(chain, W, q, dq, tau, ddq):
    """ddq = M^-1 (tau - C dq - G) into ``ddq``, and M's Cholesky pivots into W.piv."""
    _bias_and_inertia(chain, W, q, dq, tau)
    _cholesky(W.M, W.L, W.piv)
    _cholesky_solve(W.L, W.b, ddq)


@_jit
def aba_derivatives_terms(chain, W, q, dq, tau, A, B, Mi, ddq):
    """ddq, A = d ddq/dq, B = d ddq/d dq and M^-1 (n, n) into the arrays given, and M's
    Cholesky pivots into W.piv: A = -M^-1 d tau/dq and B = -M^-1 d tau/d dq, the inverse
    dynamics' partials at (q, dq, ddq)."""
    rows = chain.rows
    n = rows.shape[0]
    _bias_and_inertia(chain, W, q, dq, tau)
    _cholesky(W.M, W.L, W.piv)
    _cholesky_inverse(W.L, Mi)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s = s + Mi[i, j] * W.b[j]
        ddq[i] = s
    _forward_pass(rows, chain.gravity, dq, ddq, W.S, W.I, W.V, W.Acc, W.H, W.F)
    dtdq, dtdv = W.M, W.L  # free now
    _id_partials(rows, chain.gravity, W.S, W.I, W.V, W.Acc, W.H, W.F, W.E, dtdq, dtdv)
    for i in range(n):
        for j in range(n):
            sa = 0.0
            sb = 0.0
            for k in range(n):
                sa = sa - Mi[i, k] * dtdq[k, j]
                sb = sb - Mi[i, k] * dtdv[k, j]
            A[i, j] = sa
            B[i, j] = sb


@_jit
def rnea(chain, W, q, dq, ddq, tau):
    """tau = ID(q, dq, ddq) [N m, N] into ``tau`` (Pinocchio's ``rnea``)."""
    rows = chain.rows
    _kinematics(rows, q, W.R, W.p, W.S, W.I)
    _forward_pass(rows, chain.gravity, dq, ddq, W.S, W.I, W.V, W.Acc, W.H, W.F)
    for i in range(rows.shape[0]):
        tau[i] = _dot(_get(W.S, i), _get(W.F, i)) + rows[i, _ARMATURE] * ddq[i]


@_jit
def crba(chain, W, q, M):
    """The joint-space inertia M(q) (n, n) into ``M`` (Pinocchio's ``crba``, both
    triangles)."""
    _kinematics(chain.rows, q, W.R, W.p, W.S, W.I)
    _crba(chain.rows, W.S, W.I, W.Ic, M)


@_jit
def rnea_derivatives(chain, W, q, dq, ddq, tau, dtdq, dtdv, M):
    """tau = ID(q, dq, ddq), d tau/dq, d tau/d dq and M(q) into the arrays given
    (Pinocchio's ``computeRNEADerivatives``)."""
    rows = chain.rows
    rnea(chain, W, q, dq, ddq, tau)
    _id_partials(rows, chain.gravity, W.S, W.I, W.V, W.Acc, W.H, W.F, W.E, dtdq, dtdv)
    _crba(rows, W.S, W.I, W.Ic, M)


@_jit
def aba(chain, W, q, dq, tau, ddq):
    """ddq = M^-1 (tau - C dq - G) [rad/s^2, m/s^2] into ``ddq`` (Pinocchio's ``aba``);
    False when M(q) is not positive definite."""
    aba_terms(chain, W, q, dq, tau, ddq)
    return _positive(W.piv)


@_jit
def aba_derivatives(chain, W, q, dq, tau, A, B, Mi, ddq):
    """:func:`aba_derivatives_terms` (Pinocchio's ``computeABADerivatives``); False when
    M(q) is not positive definite."""
    aba_derivatives_terms(chain, W, q, dq, tau, A, B, Mi, ddq)
    return _positive(W.piv)
