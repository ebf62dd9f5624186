"""PD + gravity + friction feedforward: u = Kp e + Kd de + G(q) + f_hat(dq_ref).

f_hat is the nominal friction (the study's constants, dissipative sign, Eq. 4.11; none
where the run's plant has no friction, so that the model stays the plant's) at
the reference velocity, with sign(v) smoothed to tanh(v / eps), eps = 0.01 rad/s (m/s):
the torque the motion needs against friction, fed forward rather than waited for by
the PD. G(q) is the nominal model's, at the measured q. The feedforward depends on the
reference only, so it adds nothing to the partials in q and dq.

It helps only as far as the plant has that friction. A run on a plant without friction
feeds none forward (the controller's model is the plant's, and the law is PD + G(q));
before, it pushed with torque nothing resists and left the tool behind (RMS yaw error
34.7 rad), which made a "friction off" comparison one of model mismatch.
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


def pack(gains, friction: Friction | None = None) -> np.ndarray:
    """G = [the study's gains (:func:`pack_gains`), then the fed-forward friction's
    coefficients (:meth:`Friction.coefficients`) and its factor per joint: ``friction``
    with sign(v) smoothed as :data:`NOMINAL_FRICTION` is, or :data:`NOMINAL_FRICTION`
    itself when None]."""
    fed = NOMINAL_FRICTION if friction is None else Friction(
        friction.model, friction.params, FEEDFORWARD_EPS, friction.joint_scale)
    return np.concatenate((pack_gains(gains), fed.coefficients(), fed.scales(gains.n)))


@law
def pd_gravity_ff_law(G, n, j, e, de, x, vd, out):
    u, due, dude = pd_terms(G, n, j, e, de)
    c = PACKED_PER_JOINT * n  # the friction's coefficients after the gains
    f, _ = stribeck(vd, G[c + 1], G[c + 2], G[c + 3], G[c + 4], G[c + 5], G[c + 6], G[c + 7])
    # G[c]: 0 where the model has no friction; G[c + 8 + j]: the joint's factor
    stateless(out, u + G[c] * G[c + 8 + j] * f, due, dude)


CONTROLLER = ControllerLaw(
    name="pd-gravity-ff", label="PD + G(q) + friction FF", colour="tab:brown",
    equation="Kp e + Kd de + G(q) + f_hat(dq_ref)", law=pd_gravity_ff_law,
    model="gravity", pack=pack, feeds_friction=True)
