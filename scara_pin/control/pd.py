"""PD: u = Kp e + Kd de (thesis Eq. 4.5). No gravity compensation: the vertical joint
sags by about m g / Kp."""

from __future__ import annotations

import numba

from .law import KD, KP, ControllerLaw, law, stateless


@numba.njit(cache=True, nogil=True)
def pd_terms(G, n, j, e, de):
    """(Kp e + Kd de, Kp, Kd) of joint j; G starts with kp (n), kd (n)."""
    kp = G[KP * n + j]
    kd = G[KD * n + j]
    return kp * e + kd * de, kp, kd


@law
def pd_law(G, n, j, e, de, x, vd, out):
    stateless(out, *pd_terms(G, n, j, e, de))


CONTROLLER = ControllerLaw(
    name="pd", label="PD", colour="tab:red", equation="Kp e + Kd de",
    law=pd_law)
