"""PD + gravity + friction feedforward: u = Kp e + Kd de + G(q) + f_hat(dq_ref).

f_hat is the nominal friction (the study's constants, dissipative sign, Eq. 4.11) at
the reference velocity, with sign(v) smoothed to tanh(v / eps), eps = 0.01 rad/s (m/s):
the torque the motion needs against friction, fed forward rather than waited for by
the PD. G(q) is the nominal model's, at the measured q. The feedforward depends on the
reference only, so it adds nothing to the partials in q and dq.

It helps only as far as the plant has that friction: on a plant without friction it
pushes with torque nothing resists, and PD + G(q) alone tracks far better.
"""

from __future__ import annotations

import numpy as np

from ..dynamics.friction import Friction, stribeck
from .law import PACKED_PER_JOINT, ControllerLaw, law, pack_gains, stateless
from .pd import pd_terms

#: The smoothing of sign(dq_ref) in the feedforward [rad/s, m/s].
FEEDFORWARD_EPS = 0.01
#: The friction the feedforward assumes.
NOMINAL_FRICTION = Friction("dissipative", smooth_eps=FEEDFORWARD_EPS)


def pack(gains) -> np.ndarray:
    """G = [the study's gains (:func:`pack_gains`), then the nominal friction's
    coefficients (:meth:`Friction.coefficients`)]."""
    return np.concatenate((pack_gains(gains), NOMINAL_FRICTION.coefficients()))


@law
def pd_gravity_ff_law(G, n, j, e, de, x, vd, out):
    u, due, dude = pd_terms(G, n, j, e, de)
    c = PACKED_PER_JOINT * n  # the friction's coefficients after the gains
    f, _ = stribeck(vd, G[c + 1], G[c + 2], G[c + 3], G[c + 4], G[c + 5], G[c + 6], G[c + 7])
    stateless(out, u + f, due, dude)


CONTROLLER = ControllerLaw(
    name="pd-gravity-ff", label="PD + G(q) + friction FF", colour="tab:brown",
    equation="Kp e + Kd de + G(q) + f_hat(dq_ref)", law=pd_gravity_ff_law,
    model="gravity", pack=pack)
