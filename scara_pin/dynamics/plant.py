"""Plants: the rigid-body model the closed loop integrates, behind one interface.

A plant gives ``aba(q, dq, tau) -> ddq``, ``aba_derivatives(q, dq, tau) ->
(ddq, d ddq/dq, d ddq/d dq, M^-1)`` and ``inverse_dynamics(q, dq, ddq) -> tau``, each
for one state (n,). :class:`PinocchioPlant` is the default; the published
closed-form model (``scara_pin.study.thesis``) is a plant too, so the effect of the
equation errors on tracking can be measured with everything else equal.
"""

from __future__ import annotations

import functools

import numba
import numpy as np
import pinocchio as pin

from ..core.validation import choice
from ..model.params import get_preset
from ..model.robot import Robot
from .closed_form import (
    MODELS,
    LinkArrays,
    StandardForm,
    VariantForm,
    ladder,
    link_arrays,
    standard_mcg,
    variant_mcg,
)
from .codegen import ABA_SIGNATURE, DERIVATIVES_SIGNATURE, compiled_dynamics

_jit = numba.njit(cache=True, nogil=True)


class PinocchioPlant:
    """Forward and inverse dynamics of a loaded robot by Pinocchio (ABA, RNEA).

    ``compiled``: also generate the model's dynamics (:mod:`scara_pin.dynamics.codegen`, checked
    against Pinocchio here), which the engine's ROS2 loops then call from compiled code;
    :attr:`compiled` is None when the model cannot be generated or ``compiled`` is False.
    """

    name = "pinocchio"

    def __init__(self, robot: Robot, *, compiled: bool = True) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.compiled = compiled_dynamics(self.model) if compiled else None

    def aba(self, q: np.ndarray, dq: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return pin.aba(self.model, self.data, q, dq, tau)

    def aba_derivatives(self, q, dq, tau):
        """(ddq, d ddq/dq, d ddq/d dq, M^-1); ABA's derivatives compute ddq on the way."""
        ddq_dq, ddq_dv, minv = pin.computeABADerivatives(self.model, self.data, q, dq, tau)
        return self.data.ddq.copy(), ddq_dq.copy(), ddq_dv.copy(), minv.copy()

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        return pin.rnea(self.model, self.data, q, dq, ddq)


#: The published closed forms compiled by numba from the same source (``thesis``).
_variant, _standard = _jit(variant_mcg), _jit(standard_mcg)
_COMPILED_MCG = {"rprr": _variant, "rrpr": _standard}


@_jit
def _stencil(q, dq, h):
    """The 3n + 1 states of one derivative evaluation: (q, dq); (q +- h e_j, dq); and
    (q, e_j), whose C(q, e_j) gives d(C dq)/d dq."""
    n = q.shape[0]
    qs = np.empty((3 * n + 1, n))
    dqs = np.zeros((3 * n + 1, n))
    for k in range(3 * n + 1):
        qs[k] = q
    for k in range(2 * n + 1):
        dqs[k] = dq
    for j in range(n):
        qs[1 + j, j] += h
        qs[1 + n + j, j] -= h
        dqs[2 * n + 1 + j, j] = 1.0
    return qs, dqs


@_jit
def _forward(M, C, G, dq, tau):
    """ddq = M^-1 (tau - C dq - G) of one state."""
    return np.linalg.solve(M, tau - C @ dq - G)


@_jit
def _derivatives(M, C, G, dqs, tau, h):
    """(ddq, d ddq/dq, d ddq/d dq, M^-1) from M, C, G at the states of :func:`_stencil`,
    with one inverse: ddq = M^-1 (tau - C dq - G); d ddq/dq_j = -M^-1 (dM/dq_j ddq +
    d(C dq + G)/dq_j), the q-derivatives of M, C dq and G by central differences; d ddq/d
    dq = -M^-1 d(C dq)/d dq exactly (C is linear in dq: column j is C(q, e_j) dq +
    C(q, dq) e_j)."""
    n = dqs.shape[1]
    dq = dqs[0]
    Mi = np.linalg.inv(M[0])
    r = tau - G[0]
    for a in range(n):
        for b in range(n):
            r[a] -= C[0, a, b] * dq[b]
    ddq = np.zeros(n)
    for a in range(n):
        for b in range(n):
            ddq[a] += Mi[a, b] * r[b]
    A = np.zeros((n, n))
    B = np.zeros((n, n))
    w = np.empty(n)
    d = np.empty(n)
    for j in range(n):
        up, down = 1 + j, 1 + n + j
        for a in range(n):  # w = dM/dq_j ddq + d(C dq + G)/dq_j;  d = d(C dq)/d dq_j
            acc = G[up, a] - G[down, a]
            col = C[0, a, j]
            for b in range(n):
                acc += (M[up, a, b] - M[down, a, b]) * ddq[b] \
                    + (C[up, a, b] - C[down, a, b]) * dq[b]
                col += C[2 * n + 1 + j, a, b] * dq[b]
            w[a] = acc / (2.0 * h)
            d[a] = col
        for a in range(n):
            for b in range(n):
                A[a, j] -= Mi[a, b] * w[b]
                B[a, j] -= Mi[a, b] * d[b]
    return ddq, A, B, Mi


@_jit
def _into(M, C, G, dqs, tau, h, A, B, Mi, ddq):
    """:func:`_derivatives` written into the engine's flat row-major buffers."""
    ddq_, A_, B_, Mi_ = _derivatives(M, C, G, dqs, tau, h)
    ddq[:] = ddq_
    A[:] = A_.ravel()
    B[:] = B_.ravel()
    Mi[:] = Mi_.ravel()


# One compiled step per topology: numba does not cache a kernel that takes the closed
# form as an argument, and the two forms are different types.
@_jit
def _variant_into(q, dq, tau, h, links, form, A, B, Mi, ddq):
    qs, dqs = _stencil(q, dq, h)
    M, C, G = _variant(qs, dqs, links, form)
    _into(M, C, G, dqs, tau, h, A, B, Mi, ddq)


@_jit
def _standard_into(q, dq, tau, h, links, form, A, B, Mi, ddq):
    qs, dqs = _stencil(q, dq, h)
    M, C, G = _standard(qs, dqs, links, form)
    _into(M, C, G, dqs, tau, h, A, B, Mi, ddq)


@_jit
def _variant_aba_into(q, dq, tau, links, form, ddq):
    M, C, G = _variant(q.reshape((1, q.size)), dq.reshape((1, dq.size)), links, form)
    ddq[:] = _forward(M[0], C[0], G[0], dq, tau)


@_jit
def _standard_aba_into(q, dq, tau, links, form, ddq):
    M, C, G = _standard(q.reshape((1, q.size)), dq.reshape((1, dq.size)), links, form)
    ddq[:] = _forward(M[0], C[0], G[0], dq, tau)


_STEPS = {"rprr": (_variant_into, _variant_aba_into),
          "rrpr": (_standard_into, _standard_aba_into)}

# The same steps as cfuncs of the generated dynamics' signatures (scara_pin.dynamics.codegen), for
# the engine's compiled loop: P packs the link arrays (5 x 4), the form's fields (padded
# to 7) and h.
_FORM_SLOTS = 7
_PACKED = 20 + _FORM_SLOTS + 1


def _pack(links: LinkArrays, form, h: float) -> np.ndarray:
    fields = [float(x) for x in form] + [0.0] * (_FORM_SLOTS - len(form))
    return np.ascontiguousarray(np.concatenate([*links, fields, [h]]), dtype=float)


@_jit
def _links(p):
    return LinkArrays(p[0:4].copy(), p[4:8].copy(), p[8:12].copy(), p[12:16].copy(),
                      p[16:20].copy())


@_jit
def _variant_form(p):
    return VariantForm(p[20] != 0.0, p[21], p[22] != 0.0, p[23] != 0.0, p[24], p[25] != 0.0,
                       p[26])


@_jit
def _standard_form(p):
    return StandardForm(p[20] != 0.0, p[21] != 0.0, p[22] != 0.0, p[23] != 0.0, p[24])


def _variant_derivatives_c(P, q, v, tau, A, B, Mi, ddq):
    p = numba.carray(P, (_PACKED,))
    _variant_into(numba.carray(q, (4,)), numba.carray(v, (4,)), numba.carray(tau, (4,)),
                  p[27], _links(p), _variant_form(p), numba.carray(A, (16,)),
                  numba.carray(B, (16,)), numba.carray(Mi, (16,)), numba.carray(ddq, (4,)))
    return 1


def _variant_aba_c(P, q, v, tau, ddq):
    p = numba.carray(P, (_PACKED,))
    _variant_aba_into(numba.carray(q, (4,)), numba.carray(v, (4,)), numba.carray(tau, (4,)),
                      _links(p), _variant_form(p), numba.carray(ddq, (4,)))
    return 1


def _standard_derivatives_c(P, q, v, tau, A, B, Mi, ddq):
    p = numba.carray(P, (_PACKED,))
    _standard_into(numba.carray(q, (4,)), numba.carray(v, (4,)), numba.carray(tau, (4,)),
                   p[27], _links(p), _standard_form(p), numba.carray(A, (16,)),
                   numba.carray(B, (16,)), numba.carray(Mi, (16,)), numba.carray(ddq, (4,)))
    return 1


def _standard_aba_c(P, q, v, tau, ddq):
    p = numba.carray(P, (_PACKED,))
    _standard_aba_into(numba.carray(q, (4,)), numba.carray(v, (4,)), numba.carray(tau, (4,)),
                       _links(p), _standard_form(p), numba.carray(ddq, (4,)))
    return 1


_CFUNCS = {"rprr": (_variant_derivatives_c, _variant_aba_c),
           "rrpr": (_standard_derivatives_c, _standard_aba_c)}


@functools.cache
def _cfuncs(topology: str):
    """The topology's two steps compiled as cfuncs (or loaded), on first use: compiling
    them costs about 10 s on a cold cache, which an import should not pay."""
    derivatives, aba = _CFUNCS[topology]
    return (numba.cfunc(DERIVATIVES_SIGNATURE, cache=True)(derivatives),
            numba.cfunc(ABA_SIGNATURE, cache=True)(aba))


class _CompiledClosedForm:
    """The closed-form plant's two steps for the engine's compiled loop (the interface of
    :class:`~scara_pin.dynamics.codegen.CompiledDynamics`: the two addresses and P)."""

    def __init__(self, topology: str, links: LinkArrays, form, h: float) -> None:
        derivatives, aba = _cfuncs(topology)
        self.derivatives_address, self.aba_address = derivatives.address, aba.address
        self.P = _pack(links, form, h)


class ClosedFormPlant:
    """The published closed-form model as the plant (``scara_pin.study.thesis``).

    ddq = M^-1 (tau - C(q, dq) dq - G) with the published M, C, G of ``model``
    ("rprr-code" reproduces the appendix code; "rprr-text" and "rrpr-text" the
    printed equations), compiled by numba from the same functions. Derivatives: d ddq/d
    dq is exact (C is linear in dq: d(C dq)/d dq_j = C(q, e_j) dq + C(q, dq) e_j); d
    ddq/dq by central differences (the closed forms are smooth trigonometric
    polynomials).
    """

    def __init__(self, model: str = "rprr-code", params=None, *, form=None,
                 h: float = 1e-6) -> None:
        choice(model, MODELS, "published model")
        self.name = f"closed-form {model}"
        params = params or get_preset("thesis")
        topology = model.split("-")[0]
        self._links = link_arrays(params, topology)
        #: the published form by default; any rung of ``thesis.ladder`` may be given
        self._form = form if form is not None else ladder(model, params.gravity)[0].form
        self._fn = _COMPILED_MCG[topology]
        self._into, self._aba_into = _STEPS[topology]
        self.h = h
        #: the same steps as cfuncs, which the engine's compiled loop calls
        self.compiled = _CompiledClosedForm(topology, self._links, self._form, h)

    def _mcg(self, q, dq):
        return self._fn(q, dq, self._links, self._form)

    def aba(self, q, dq, tau) -> np.ndarray:
        q, dq, tau = (np.asarray(a, dtype=float) for a in (q, dq, tau))
        M, C, G = self._mcg(q[None], dq[None])
        return _forward(M[0], C[0], G[0], dq, tau)

    def aba_derivatives(self, q, dq, tau):
        q, dq, tau = (np.asarray(a, dtype=float) for a in (q, dq, tau))
        qs, dqs = _stencil(q, dq, self.h)
        M, C, G = self._mcg(qs, dqs)
        return _derivatives(M, C, G, dqs, tau, self.h)

    def aba_derivatives_into(self, q, dq, tau, A, B, Mi, ddq) -> None:
        """:meth:`aba_derivatives` into the engine's flat buffers (float64, C order: A,
        B, M^-1 row-major n * n, ddq n), in one compiled call."""
        self._into(q, dq, tau, self.h, self._links, self._form, A, B, Mi, ddq)

    def aba_into(self, q, dq, tau, ddq) -> None:
        """:meth:`aba` into the buffer ``ddq`` (float64, n)."""
        self._aba_into(q, dq, tau, self._links, self._form, ddq)

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        M, C, G = self._mcg(np.asarray(q, float)[None], np.asarray(dq, float)[None])
        return M[0] @ ddq + C[0] @ dq + G[0]
