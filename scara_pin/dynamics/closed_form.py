"""The published closed-form dynamics (thesis Eqs. 3.21-3.28 and the appendix code), as
printed, and their error ladders; their check against Pinocchio is
:mod:`scara_pin.study.thesis`.

Three published models are implemented literally:

- ``rprr-text``: the variant, Eqs. 3.21-3.25 (with C11 as in Eq. 3.23, where p6 is
  missing);
- ``rprr-code``: the variant, the appendix MATLAB function
  ``system_time_4dof_APDSMC`` (the model that produced the published results);
- ``rrpr-text``: the standard SCARA, Eqs. 3.27-3.28 (G has three rows as printed;
  a zero fourth row is appended).

Parameters follow the code: ``m``, ``L``, ``I`` per link in the topology's joint
order, ``r = L / 2``. For the standard SCARA the link after joint i is link i:
arm, forearm, slider, tool.

Each model has an *error ladder*: a sequence of single corrections, each a named step
that changes the model in one identified way, that ends at a closed form derived
independently for this toolkit (COM at r from the proximal axis).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..core.validation import as_state, choice
from ..model.params import PUBLISHED_GRAVITY, RobotParams, get_preset

MODELS = ("rprr-text", "rprr-code", "rrpr-text")


class LinkArrays(NamedTuple):
    """Per-link parameters in a topology's joint order (arrays of 4). A NamedTuple, as
    the forms below, so that numba compiles the same closed forms
    (:mod:`scara_pin.dynamics.plant`)."""

    m: np.ndarray  #: masses [kg]
    L: np.ndarray  #: lengths [m]
    r: np.ndarray  #: COM distances as the code uses them, r = L/2 [m]
    com: np.ndarray  #: true COM distances from the proximal axis (Part.com) [m]
    I: np.ndarray  #: Izz about the COM [kg m^2]


def link_arrays(params: RobotParams, topology: str) -> LinkArrays:
    """Parameter arrays in the joint order of ``topology`` (payload lumped into the tool)."""
    p = params
    order = (p.arm, p.slider, p.forearm, p.tool) if topology == "rprr" else \
        (p.arm, p.forearm, p.slider, p.tool)
    m = np.array([part.mass for part in order])
    m[3] += p.payload
    L = np.array([part.length for part in order])
    return LinkArrays(m=m, L=L, r=L / 2.0, com=np.array([part.com for part in order]),
                      I=np.array([part.izz for part in order]))


# ------------------------------------------------------------------ the variant, R-P-R-R
class VariantForm(NamedTuple):
    """Switches that select one published or corrected version of Eqs. 3.21-3.25."""

    #: Eq. 3.22 prints L2 (the slider's length) in p1 and p2; the code has L3
    slider_length_in_p12: bool = False
    m13_factor: float = 0.5     #: Eq. 3.21: p3 + 0.5 p2 c3; the code: 0.5 * (p2 / 2)
    c11_has_p6: bool = True     #: Eq. 3.23 prints C11 = -dtheta3 (p6 missing)
    c13_uses_angle: bool = False  #: Eq. 3.23 prints (theta1 + dtheta3) for (dtheta1 + dtheta3)
    c31_sign: float = +1.0      #: the code has C(3,1) = -dq1 p6; the text +dtheta1 p6
    com_at_L_plus_r: bool = True  #: pseudo-inertia puts the COM at L + r (Eq. 3.19 usage)
    g: float = 9.81


def variant_mcg(q, dq, links: LinkArrays, form: VariantForm):
    """M, C, G of the R-P-R-R variant in the closed form selected by ``form``.

    q, dq : (N, 4) -> M (N, 4, 4), C (N, 4, 4), G (N, 4)
    """
    m, L, r, I = links.m, links.L, links.r, links.I
    L1, L3 = L[0], L[2]
    Lp = L[1] if form.slider_length_in_p12 else L3
    t3 = q[:, 2]
    c3, s3 = np.cos(t3), np.sin(t3)
    if form.com_at_L_plus_r:  # Eqs. 3.22 and 3.24 as printed (COM at L + r)
        p1 = (I.sum() + m[0] * r[0] ** 2 + m[2] * r[2] ** 2 + L1**2 * (m[0] + m[1])
              + (L1**2 + Lp**2) * (m[3] + m[2]) + 2 * (L1 * m[0] * r[0] + L3 * m[2] * r[2]))
        p2 = 2 * (L1 * Lp * (m[2] + m[3]) + L1 * m[2] * r[2])
        p3 = I[2] + I[3] + m[2] * r[2] ** 2 + L3**2 * (m[2] + m[3]) + 2 * L3 * m[2] * r[2]
        h = (L3 * m[2] + L3 * m[3] + m[2] * r[2]) * L1
    else:  # derived here: COM of arm and forearm at ``com`` from the proximal axis
        a1, a3 = links.com[0], links.com[2]
        p1 = I.sum() + m[0] * a1**2 + L1**2 * (m[1] + m[2] + m[3]) + m[2] * a3**2 + m[3] * L3**2
        p2 = 2 * L1 * (m[2] * a3 + m[3] * L3)
        p3 = I[2] + I[3] + m[2] * a3**2 + m[3] * L3**2
        h = L1 * (m[2] * a3 + m[3] * L3)
    p4 = m[1] + m[2] + m[3]
    p5 = I[3]
    p6 = h * s3
    n = len(q)
    M = np.zeros((n, 4, 4))
    M[:, 0, 0] = p1 + p2 * c3
    M[:, 0, 2] = M[:, 2, 0] = p3 + form.m13_factor * p2 * c3
    M[:, 1, 1] = p4
    M[:, 2, 2] = p3
    M[:, 0, 3] = M[:, 3, 0] = M[:, 2, 3] = M[:, 3, 2] = M[:, 3, 3] = p5
    C = np.zeros((n, 4, 4))
    C[:, 0, 0] = -dq[:, 2] * p6 if form.c11_has_p6 else -dq[:, 2]
    first = q[:, 0] if form.c13_uses_angle else dq[:, 0]
    C[:, 0, 2] = -(first + dq[:, 2]) * p6
    C[:, 2, 0] = form.c31_sign * dq[:, 0] * p6
    G = np.zeros((n, 4))
    G[:, 1] = form.g * (m[1] + m[2] + m[3])
    return M, C, G


# ------------------------------------------------------------------ the standard SCARA, R-R-P-R
class StandardForm(NamedTuple):
    """Switches that select the printed or a corrected version of Eqs. 3.27-3.28."""

    #: Eq. 3.28 prints m3 r3^2, m3 r3, 2 L3 m3 r3 for m2 r2^2, m2 r2, 2 L2 m2 r2
    index_typos: bool = False
    c12_uses_angle: bool = False  #: Eq. 3.27 prints (theta1 + dtheta2) for (dtheta1 + dtheta2)
    gravity_on_joint1: bool = False  #: Eq. 3.27 puts g (m2 + m3 + m4) on joint 1 (3 rows)
    com_at_L_plus_r: bool = True
    g: float = 9.81


def standard_mcg(q, dq, links: LinkArrays, form: StandardForm):
    """M, C, G of the standard R-R-P-R SCARA in the closed form selected by ``form``.

    q, dq : (N, 4) -> M (N, 4, 4), C (N, 4, 4), G (N, 4)
    """
    m, L, r, I = links.m, links.L, links.r, links.I
    L1, L2, L3 = L[0], L[1], L[2]
    c2, s2 = np.cos(q[:, 1]), np.sin(q[:, 1])
    if form.com_at_L_plus_r:  # Eq. 3.28 structure (COM at L + r)
        mr2 = m[2] * r[2] ** 2 if form.index_typos else m[1] * r[1] ** 2
        mr = m[2] * r[2] if form.index_typos else m[1] * r[1]
        lmr = L3 * m[2] * r[2] if form.index_typos else L2 * m[1] * r[1]
        p1 = (I.sum() + m[0] * r[0] ** 2 + mr2 + L1**2 * m.sum() + L2**2 * (m[1] + m[2] + m[3])
              + 2 * (L1 * m[0] * r[0] + L2 * m[1] * r[1]))
        p2 = 2 * (L1 * L2 * (m[1] + m[2] + m[3]) + L1 * mr)
        p3 = I[1:].sum() + m[1] * r[1] ** 2 + L2**2 * (m[1] + m[2] + m[3]) + 2 * lmr
        h = (L2 * m[1] + L2 * m[2] + L2 * m[3] + m[1] * r[1]) * L1
    else:  # derived here: COM of arm and forearm at ``com`` from the proximal axis
        a1, a2 = links.com[0], links.com[1]
        p1 = I.sum() + m[0] * a1**2 + L1**2 * (m[1] + m[2] + m[3]) + m[1] * a2**2 \
            + (m[2] + m[3]) * L2**2
        p2 = 2 * L1 * (m[1] * a2 + (m[2] + m[3]) * L2)
        p3 = I[1:].sum() + m[1] * a2**2 + (m[2] + m[3]) * L2**2
        h = L1 * (m[1] * a2 + (m[2] + m[3]) * L2)
    p4 = m[2] + m[3]
    p5 = I[3]
    p6 = h * s2
    n = len(q)
    M = np.zeros((n, 4, 4))
    M[:, 0, 0] = p1 + p2 * c2
    M[:, 0, 1] = M[:, 1, 0] = p3 + 0.5 * p2 * c2
    M[:, 1, 1] = p3
    M[:, 2, 2] = p4
    M[:, 0, 3] = M[:, 3, 0] = M[:, 1, 3] = M[:, 3, 1] = M[:, 3, 3] = p5
    C = np.zeros((n, 4, 4))
    C[:, 0, 0] = -dq[:, 1] * p6
    first = q[:, 0] if form.c12_uses_angle else dq[:, 0]
    C[:, 0, 1] = -(first + dq[:, 1]) * p6
    C[:, 1, 0] = dq[:, 0] * p6
    G = np.zeros((n, 4))
    if form.gravity_on_joint1:
        G[:, 0] = form.g * (m[1] + m[2] + m[3])
    else:
        G[:, 2] = form.g * (m[2] + m[3])
    return M, C, G


# ------------------------------------------------------------------ ladders
@dataclass(frozen=True)
class Step:
    """One rung of an error ladder: a named correction and the form after it."""

    name: str
    cause: str
    form: object


def ladder(model: str, gravity: float = 9.81) -> list[Step]:
    """The error ladder of a published model: step 0 is the model as published;
    each later step fixes one error; the last equals the derived closed form."""
    choice(model, MODELS, "published model")
    if model == "rprr-text":
        f = VariantForm(slider_length_in_p12=True, c11_has_p6=False, c13_uses_angle=True, g=9.81)
        steps = [Step("as printed", "Eqs. 3.21-3.25 as printed", f)]
        fixes = [
            ("L2->L3 in p1, p2", "Eq. 3.22 prints L2 (the slider length) where the code and "
             "the derivation have L3", dict(slider_length_in_p12=False)),
            ("p6 in C11", "Eq. 3.23 prints C11 = -dtheta3 without the factor p6 "
             "(Eq. 3.26 has it)", dict(c11_has_p6=True)),
            ("dtheta1 in C13", "Eq. 3.23 prints (theta1 + dtheta3) for (dtheta1 + dtheta3)",
             dict(c13_uses_angle=False)),
        ]
    elif model == "rprr-code":
        f = VariantForm(m13_factor=0.25, c31_sign=-1.0, g=PUBLISHED_GRAVITY)
        steps = [Step("as coded", "appendix function system_time_4dof_APDSMC", f)]
        fixes = [
            ("0.5 p2 in M13", "the code's M(1,3) = M(3,1) uses 0.5*c3*(p2/2) = p2/4, "
             "the text and the derivation p2/2", dict(m13_factor=0.5)),
            ("sign of C31", "the code's C(3,1) = -dq1 p6 has the opposite sign to the text "
             "and the derivation (+dtheta1 p6)", dict(c31_sign=+1.0)),
        ]
        if gravity != PUBLISHED_GRAVITY:
            fixes.append(("g", f"the code uses g = {PUBLISHED_GRAVITY}, the model {gravity}",
                          dict(g=gravity)))
    else:
        f = StandardForm(index_typos=True, c12_uses_angle=True, gravity_on_joint1=True, g=9.81)
        steps = [Step("as printed", "Eqs. 3.27-3.28 as printed (G padded to 4 rows)", f)]
        fixes = [
            ("r2 for r3 in p1-p3", "Eq. 3.28 prints m3 r3^2, L1 m3 r3 and 2 L3 m3 r3 where the "
             "forearm terms m2 r2^2, L1 m2 r2 and 2 L2 m2 r2 belong", dict(index_typos=False)),
            ("dtheta1 in C12", "Eq. 3.27 prints (theta1 + dtheta2) for (dtheta1 + dtheta2)",
             dict(c12_uses_angle=False)),
            ("G on joint 3", "Eq. 3.27 puts g (m2 + m3 + m4) on joint 1 with 3 rows; gravity "
             "acts on the prismatic joint 3 with the lifted mass m3 + m4",
             dict(gravity_on_joint1=False)),
        ]
    if model != "rprr-code" and gravity != 9.81:
        fixes.append(("g", f"the text uses g = 9.81, the model {gravity}", dict(g=gravity)))
    fixes.append(("COM at r", "the pseudo-inertia (Eq. 3.19) takes the COM at +r from the "
                  "distal DH frame, i.e. at L + r from the proximal axis ((L + r)^2 terms in "
                  "p1, p3); the parts' COM is at r", dict(com_at_L_plus_r=False)))
    for name, cause, change in fixes:
        f = f._replace(**change)
        steps.append(Step(name, cause, f))
    return steps


def published_mcg(model: str, q, dq, params: RobotParams | None = None, *, form=None):
    """M, C, G of a published model (or of ``form``) for states q, dq : (4,) or (N, 4)."""
    choice(model, MODELS, "published model")
    params = params or get_preset("thesis")
    topology = model.split("-")[0]
    q = as_state(q, 4, "q")
    dq = as_state(dq, 4, "dq")
    single = q.ndim == 1
    q2, dq2 = np.atleast_2d(q), np.atleast_2d(dq)
    form = form if form is not None else ladder(model, params.gravity)[0].form
    fn = variant_mcg if topology == "rprr" else standard_mcg
    M, C, G = fn(q2, dq2, link_arrays(params, topology), form)
    return (M[0], C[0], G[0]) if single else (M, C, G)
