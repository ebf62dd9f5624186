"""PD + sliding mode: u = Kp e + Kd de + Ks sat(s / phi), s = de + lam e
(thesis Eq. 4.8; sat clips to [-1, 1], the boundary layer of width phi)."""

from __future__ import annotations

import numba

from .law import INV_PHI, KS, KS_LAM_OVER_PHI, KS_OVER_PHI, LAM, ControllerLaw, law, stateless
from .pd import pd_terms


@numba.njit(cache=True, nogil=True)
def pd_smc_terms(G, n, j, e, de):
    """(u, du/de, du/d de) of Kp e + Kd de + Ks sat(s / phi); inside the layer
    du/de = Kp + Ks lam/phi and du/d de = Kd + Ks/phi (G as :func:`pack_gains`)."""
    u, due, dude = pd_terms(G, n, j, e, de)
    z = (de + G[LAM * n + j] * e) * G[INV_PHI * n + j]
    sat = min(max(z, -1.0), 1.0)
    u += G[KS * n + j] * sat
    if sat == z:
        due = due + G[KS_LAM_OVER_PHI * n + j]
        dude = dude + G[KS_OVER_PHI * n + j]
    return u, due, dude


@law
def pd_smc_law(G, n, j, e, de, x, vd, out):
    stateless(out, *pd_smc_terms(G, n, j, e, de))


CONTROLLER = ControllerLaw(
    name="pd-smc", label="PD + SMC", colour="tab:blue",
    equation="Kp e + Kd de + Ks sat(s / phi)", law=pd_smc_law,
    gains_used=("kp", "kd", "ks", "lam", "phi"))
