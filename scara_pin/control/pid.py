"""PID with anti-windup: u = Kp e + Kd de + Ki x, dx/dt = e, x(0) = 0, where the
integral stops growing while its term is at its clamp: dx/dt = 0 when Ki x >= I_max and
e > 0, or Ki x <= -I_max and e < 0 (conditional integration).

Its own parameters (packed after the study's gains, :data:`PARAMETERS`): ``ki`` [N m/(rad
s), N/(m s)], by default Kp^2 / (10 Kd), the integral's zero a decade below the PD's
corner Kp / Kd; and ``i_max`` [N m, N], the most the integral term may give, by default
what Kp gives at 0.05 rad (0.05 m) of error.
"""

from __future__ import annotations

import numpy as np

from .law import ControllerLaw, Parameter, law, parameter_offsets
from .pd import pd_terms

PARAMETERS = (
    Parameter("ki", ("N m/(rad s)", "N/(m s)"), lambda g: g.kp**2 / (10.0 * np.maximum(
        g.kd, 1e-12)), "integral gain Ki: u gains Ki times the integral of e"),
    Parameter("i_max", ("N m", "N"), lambda g: 0.05 * g.kp,
              "clamp of the integral term |Ki x| (anti-windup)"),
)
KI, I_MAX = parameter_offsets(PARAMETERS)


@law
def pid_law(G, n, j, e, de, x, vd, out):
    u, due, dude = pd_terms(G, n, j, e, de)
    ki = G[KI * n + j]
    ui = ki * x
    held = (ui >= G[I_MAX * n + j] and e > 0.0) or (ui <= -G[I_MAX * n + j] and e < 0.0)
    out[0] = u + ui
    out[1] = due
    out[2] = dude
    out[3] = ki
    out[4] = 0.0 if held else e
    out[5] = 0.0 if held else 1.0
    out[6] = 0.0


CONTROLLER = ControllerLaw(
    name="pid", label="PID (anti-windup)", colour="tab:olive",
    equation="Kp e + Kd de + Ki int e dt, the integral clamped at |Ki x| <= I_max",
    law=pid_law, stateful=True, parameters=PARAMETERS)
