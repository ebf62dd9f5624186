"""Joint friction: the published Stribeck model (Eq. 4.11, sign as printed) and a
dissipative one, with analytic derivatives with respect to dq.

The plant is ``M ddq = u - f - C dq - G`` (the appendix code), with

    published:    f = k [ -(fc + (fs - fc) exp(-(dq/ft)^2)) sign(dq) + b dq ]
    dissipative:  f = k [ +(fc + (fs - fc) exp(-(dq/ft)^2)) sign(dq) + b dq ]

and k = 2 (the code's ``f = 2*f``). With the published sign the Coulomb/Stribeck
part pushes *along* the velocity (it adds energy); only the viscous part
dissipates. ``dissipative`` resists motion in full and is the default for new
studies. ``sign`` may be the discontinuous ``sign`` (as published) or a smooth
``tanh(dq / eps)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .validation import choice, positive

MODELS = ("published", "dissipative", "none")


@dataclass(frozen=True)
class FrictionParams:
    """Friction parameters of the appendix code, the same on every joint.

    b [N m s/rad], fc, fs [N m], ft [rad/s], factor: the code's ``f = 2*f``.
    (The code also declares ``friction.delta = 2``, which it never reads.)
    """

    b: float = 1.5
    fc: float = 3.0
    fs: float = 5.0
    ft: float = 100.0
    factor: float = 2.0

    def __post_init__(self) -> None:
        for name in ("b", "fc", "fs", "factor"):
            positive(getattr(self, name), f"friction {name}", allow_zero=True)
        positive(self.ft, "friction ft")

    def scaled(self, factor: float) -> FrictionParams:
        """All friction forces multiplied by ``factor`` (b, fc, fs scaled; ft kept)."""
        positive(factor, "friction scale", allow_zero=True)
        return FrictionParams(self.b * factor, self.fc * factor, self.fs * factor, self.ft,
                              self.factor)


@dataclass(frozen=True)
class Friction:
    """A friction model: ``torque(dq)`` is f of ``M ddq = u - f - C dq - G``.

    model : "published" | "dissipative" | "none"
    params : FrictionParams
    smooth_eps : None for sign(dq) (as published), or eps [rad/s] for tanh(dq / eps)
    """

    model: str = "dissipative"
    params: FrictionParams = FrictionParams()
    smooth_eps: float | None = None

    def __post_init__(self) -> None:
        choice(self.model, MODELS, "friction model")
        if self.smooth_eps is not None:
            positive(self.smooth_eps, "smooth_eps")

    def torque(self, dq: np.ndarray) -> np.ndarray:
        """Friction torque f(dq) [N m, N], same shape as dq."""
        return self.torque_and_derivative(dq, derivative=False)[0]

    def derivative(self, dq: np.ndarray) -> np.ndarray:
        """Diagonal of df/d(dq) (sign: the a.e. derivative, 0 at the jump)."""
        return self.torque_and_derivative(dq)[1]

    def torque_and_derivative(self, dq: np.ndarray, *, derivative: bool = True):
        """(f(dq), df/d(dq) or None), elementwise.

        g = fc + (fs - fc) exp(-(dq/ft)^2), f = k (c g sigma(dq) + b dq), c = -1 (published)
        or +1 (dissipative); df/d dq = k (c (g' sigma + g sigma') + b).
        """
        if self.model == "none":
            return np.zeros_like(dq), (np.zeros_like(dq) if derivative else None)
        p = self.params
        kc = p.factor * (-1.0 if self.model == "published" else 1.0)
        x = dq * (1.0 / p.ft)
        ex = np.exp(-(x * x))
        kcg = kc * p.fc + (kc * (p.fs - p.fc)) * ex  # k c g
        if self.smooth_eps is None:
            sig = np.sign(dq)
        else:
            sig = np.tanh(dq * (1.0 / self.smooth_eps))
        kb = p.factor * p.b
        f = kcg * sig + kb * dq
        if not derivative:
            return f, None
        # k c g' sigma = k c (fs - fc) (-2 x / ft) exp(-x^2) sigma
        df = ((kc * (p.fs - p.fc) * -2.0 / p.ft) * x * ex) * sig + kb
        if self.smooth_eps is not None:
            df += kcg * (1.0 - sig * sig) * (1.0 / self.smooth_eps)
        return f, df
