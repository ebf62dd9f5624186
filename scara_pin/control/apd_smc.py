"""Adaptive PD + sliding mode: u = tau_hat + Kp e + Kd de + Ks sat(s / phi),
d tau_hat / dt = sigma s, tau_hat(0) = 0 (thesis Eqs. 4.9, 4.10)."""

from __future__ import annotations

from .law import LAM, SIGMA, ControllerLaw, law
from .pd_smc import pd_smc_terms


@law
def apd_smc_law(G, n, j, e, de, x, vd, out):
    u, due, dude = pd_smc_terms(G, n, j, e, de)
    sigma = G[SIGMA * n + j]
    out[0] = u + x
    out[1] = due
    out[2] = dude
    out[3] = 1.0
    out[4] = sigma * (de + G[LAM * n + j] * e)
    out[5] = sigma * G[LAM * n + j]
    out[6] = sigma


CONTROLLER = ControllerLaw(
    name="apd-smc", label="adaptive PD + SMC", colour="tab:green",
    equation="tau_hat + Kp e + Kd de + Ks sat(s / phi), d tau_hat/dt = sigma s",
    law=apd_smc_law, stateful=True,
    gains_used=("kp", "kd", "ks", "lam", "phi", "sigma"))
