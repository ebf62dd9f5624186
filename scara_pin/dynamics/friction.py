"""Joint friction: the published Stribeck model (Eq. 4.11, sign as printed) and a
dissipative one, with analytic derivatives with respect to dq.

The plant is ``M ddq = u - f - C dq - G`` (the appendix code), with

    published:    f = k [ -(fc + (fs - fc) exp(-(dq/ft)^2)) sign(dq) + b dq ]
    dissipative:  f = k [ +(fc + (fs - fc) exp(-(dq/ft)^2)) sign(dq) + b dq ]

and k = 2 (the code's ``f = 2*f``), the same on every joint as in the study, or times a
factor per joint (``joint_scale``; :func:`sized_to_actuators` gives each joint the share of
its actuator's rated torque that the study's friction is of the base's). With the
published sign the Coulomb/Stribeck
part pushes *along* the velocity (it adds energy); only the viscous part
dissipates. ``dissipative`` resists motion in full and is the default for new
studies. ``sign`` may be the discontinuous ``sign`` (as published) or a smooth
``tanh(dq / eps)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..core.errors import ScaraPinError
from ..core.validation import choice, positive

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
    joint_scale : None (the study's: the same friction on every joint), or one factor >= 0
    per joint on the whole of f (Coulomb, Stribeck and viscous), in the joints' order
    source : where the per-joint factors come from, in words (for tables and reports)
    """

    model: str = "dissipative"
    params: FrictionParams = FrictionParams()
    smooth_eps: float | None = None
    joint_scale: tuple[float, ...] | None = None
    source: str = "the study's constants on every joint"

    def __post_init__(self) -> None:
        choice(self.model, MODELS, "friction model")
        if self.smooth_eps is not None:
            positive(self.smooth_eps, "smooth_eps")
        if self.joint_scale is not None:
            scale = tuple(positive(x, f"friction joint_scale[{j}]", allow_zero=True)
                          for j, x in enumerate(self.joint_scale))
            if not scale:
                raise ScaraPinError("friction joint_scale must give one factor per joint")
            object.__setattr__(self, "joint_scale", scale)

    def scales(self, n: int) -> np.ndarray:
        """The factor on f per joint, (n,): ones without ``joint_scale``."""
        if self.joint_scale is None:
            return np.ones(n)
        if len(self.joint_scale) != n:
            raise ScaraPinError(f"the friction gives {len(self.joint_scale)} joint factors "
                                f"for a robot of {n} joints")
        return np.array(self.joint_scale)

    def magnitudes(self) -> tuple[float, float, float]:
        """(k b, k fc, k max(fs, fc)): the viscous coefficient [N m s/rad] and the Coulomb
        and static forces [N m] the plant applies (per metre and N on a slider); zeros
        without friction."""
        if self.model == "none":
            return 0.0, 0.0, 0.0
        p = self.params
        return p.factor * p.b, p.factor * p.fc, p.factor * max(p.fs, p.fc)

    def coefficients(self) -> np.ndarray:
        """The model as the numbers :func:`stribeck` takes, (active, k c, fc, fs, ft, k b,
        smooth, eps) with c = -1 (published) or +1 (dissipative): the one place where the
        sign and the factor k are applied (the engine copies these into its workspace)."""
        p = self.params
        kc = p.factor * (-1.0 if self.model == "published" else 1.0)
        return np.array([float(self.model != "none"), kc, p.fc, p.fs, p.ft, p.factor * p.b,
                         float(self.smooth_eps is not None), self.smooth_eps or 1.0])

    def torque(self, dq: np.ndarray) -> np.ndarray:
        """Friction torque f(dq) [N m, N], same shape as dq."""
        return self.torque_and_derivative(dq)[0]

    def derivative(self, dq: np.ndarray) -> np.ndarray:
        """Diagonal of df/d(dq) (sign: the a.e. derivative, 0 at the jump)."""
        return self.torque_and_derivative(dq)[1]

    def torque_and_derivative(self, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(f(dq), df/d(dq)), elementwise, by the engine's own :func:`stribeck`; with
        ``joint_scale`` the last axis of dq is the joints'."""
        v = np.asarray(dq, dtype=float)
        f, df = np.empty_like(v), np.empty_like(v)
        _stribeck_many(v.reshape(-1), self.coefficients(), f.reshape(-1), df.reshape(-1))
        if self.joint_scale is not None:
            k = self.scales(v.shape[-1] if v.ndim else 1)
            f, df = f * k, df * k
        return f, df


def sized_to_actuators(friction: Friction, actuators) -> Friction:
    """``friction`` on each joint in proportion to its actuator's rated torque: joint j
    gets the factor T_rated,j / T_rated,1, so that its friction is the same share of what
    its actuator gives continuously as the study's constants are of the base's (with the
    default set, 10 N m static friction against the base's 76.2 N m: 13 %; a slider's
    factor is a force over the base's torque, its friction in N). The study itself puts
    the same 10 N m on every joint, a 2e-4 kg m^2 tool included: that is ``friction``
    without this."""
    rated = np.array([a.rated_torque for a in actuators])
    return Friction(friction.model, friction.params, friction.smooth_eps,
                    tuple(float(x) for x in rated / rated[0]),
                    f"the study's constants on the base, and on each joint the same share of "
                    f"its actuator's rated torque ({100 * friction.magnitudes()[2] / rated[0]:.0f}"
                    " % of it at rest)")


def study_friction_sized(actuators) -> Friction:
    """The comparison plant's friction: the study's constants with the dissipative sign,
    on each joint the share of its actuator's rated torque (:func:`sized_to_actuators`)."""
    return sized_to_actuators(Friction("dissipative"), actuators)


def or_dissipative(friction: Friction | None) -> Friction:
    """``friction``, or the study's friction with the dissipative sign when None (the
    default of the gain rule, the stability scans and the timing)."""
    return Friction("dissipative") if friction is None else friction


@numba.njit(cache=True, nogil=True)
def stribeck(v, kc, fc, fs, ft, kb, smooth, eps):
    """(f, df/dv) of one joint at velocity v (Eq. 4.11; ``kc`` = k c carries the sign).

    g = fc + (fs - fc) exp(-(v/ft)^2), f = kc g sigma(v) + kb v, sigma = sign(v) or
    tanh(v / eps) when ``smooth`` != 0; df/dv = kc (g' sigma + g sigma') + kb.
    """
    x = v * (1.0 / ft)
    ex = math.exp(-(x * x))
    kcg = kc * fc + (kc * (fs - fc)) * ex
    if smooth == 0.0:
        sig = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    else:
        sig = math.tanh(v * (1.0 / eps))
    f = kcg * sig + kb * v
    # kc g' sigma = kc (fs - fc) (-2 x / ft) exp(-x^2) sigma
    df = ((kc * (fs - fc) * -2.0 / ft) * x * ex) * sig + kb
    if smooth != 0.0:
        df += kcg * (1.0 - sig * sig) * (1.0 / eps)
    return f, df


@numba.njit(cache=True, nogil=True)
def _stribeck_many(v, c, f, df):
    for i in range(v.size):
        if c[0] == 0.0:
            f[i], df[i] = 0.0, 0.0
        else:
            f[i], df[i] = stribeck(v[i], c[1], c[2], c[3], c[4], c[5], c[6], c[7])
