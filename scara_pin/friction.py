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

    @property
    def _coulomb_sign(self) -> float:
        return -1.0 if self.model == "published" else 1.0

    def _sign(self, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(sigma(dq), d sigma/d dq)."""
        if self.smooth_eps is None:
            return np.sign(dq), np.zeros_like(dq)
        th = np.tanh(dq / self.smooth_eps)
        return th, (1.0 - th * th) / self.smooth_eps

    def torque(self, dq: np.ndarray) -> np.ndarray:
        """Friction torque f(dq) [N m, N], same shape as dq."""
        if self.model == "none":
            return np.zeros_like(dq)
        p = self.params
        g = p.fc + (p.fs - p.fc) * np.exp(-((dq / p.ft) ** 2))
        sig, _ = self._sign(dq)
        return p.factor * (self._coulomb_sign * g * sig + p.b * dq)

    def derivative(self, dq: np.ndarray) -> np.ndarray:
        """Diagonal of df/d(dq) (sign: the a.e. derivative, 0 at the jump)."""
        if self.model == "none":
            return np.zeros_like(dq)
        p = self.params
        ex = np.exp(-((dq / p.ft) ** 2))
        g = p.fc + (p.fs - p.fc) * ex
        dg = (p.fs - p.fc) * ex * (-2.0 * dq / p.ft**2)
        sig, dsig = self._sign(dq)
        return p.factor * (self._coulomb_sign * (dg * sig + g * dsig) + p.b)


def make_friction(model: str = "dissipative", *, scale: float = 1.0,
                  smooth_eps: float | None = None) -> Friction:
    """A :class:`Friction` with the code's parameters scaled by ``scale``."""
    return Friction(model, FrictionParams().scaled(scale), smooth_eps)
