"""What a controller is to the engine: one compiled law, its parameters, its model term.

A controller module (``scara_pin/control/<name>.py``) defines a :class:`ControllerLaw`:
its law, written once as a numba ``cfunc`` of :data:`LAW_SIGNATURE`, is the function the
engine's kernels call at every stage (through its address, so the kernels compile and
cache once for every controller), and the one that scipy's right-hand side, the
result's recorded torques and :func:`scara_pin.control.evaluate` call.

The law of joint j, given the errors e = q_ref - q and de = dq_ref - dq as measured, the
controller's state x (tau_hat for an adaptive law; integrated by the engine) and the
reference velocity vd, writes into ``out``:

- out[0]: u_j, the torque [N m, N] (``model = "inverse-dynamics"``: the feedback
  acceleration a_j [rad/s^2, m/s^2], and u = rnea(q, dq, ddq_ref + a));
- out[1], out[2], out[3]: du_j/de_j, du_j/d(de_j), du_j/dx_j;
- out[4], out[5], out[6]: dx_j/dt and its partials in e_j and de_j.

Partials are the a.e. ones (0 where a saturation is active). ``model = "gravity"`` adds
G(q) of the nominal model (at the measured q) to u. A law may carry no state: then
out[3:7] = 0 and x stays 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np
from numba import types

from ..core.errors import ScaraPinError

#: (G, n, j, e, de, x, vd, out): G the law's parameters (:attr:`ControllerLaw.pack`),
#: n joints, j the joint; out the 7 outputs of the module docstring.
LAW_SIGNATURE = types.void(types.CPointer(types.float64), types.int64, types.int64,
                           types.float64, types.float64, types.float64, types.float64,
                           types.CPointer(types.float64))
#: Number of outputs a law writes.
LAW_OUTPUTS = 7
#: The nominal model term a law asks for, as the engine codes it.
MODEL_TERMS = {"none": 0, "gravity": 1, "inverse-dynamics": 2}


class CompiledLaw:
    """``fn`` as a numba cfunc of LAW_SIGNATURE, compiled (or loaded from numba's cache)
    on first use of :attr:`address` or :attr:`ctypes`: importing the package compiles
    nothing, and a command that runs no simulation loads no law."""

    def __init__(self, fn: Callable) -> None:
        self.fn = fn
        self._cfunc = None

    @property
    def cfunc(self):
        """The compiled cfunc."""
        if self._cfunc is None:
            self._cfunc = numba.cfunc(LAW_SIGNATURE, cache=True, nopython=True)(self.fn)
        return self._cfunc

    @property
    def address(self) -> int:
        """The machine address the kernels call."""
        return self.cfunc.address

    @property
    def ctypes(self):
        """The law as a ctypes function (Python calls: :func:`scara_pin.control.evaluate`)."""
        return self.cfunc.ctypes


def law(fn: Callable) -> CompiledLaw:
    """``fn`` as a controller law: a numba cfunc of LAW_SIGNATURE, compiled on first use
    (:class:`CompiledLaw`)."""
    return CompiledLaw(fn)


@numba.njit(cache=True, nogil=True)
def stateless(out, u, du_de, du_dde):
    """Write the outputs of a law without state: u and its partials, zeros for the rest."""
    out[0] = u
    out[1] = du_de
    out[2] = du_dde
    for k in range(3, LAW_OUTPUTS):
        out[k] = 0.0


#: The blocks of :func:`pack_gains`'s G, n values each, in order: a law reads joint j's
#: value of block B at G[B * n + j], with B one of the offsets below (derived here, never
#: written as a number in a law).
PACKED = ("kp", "kd", "ks", "lam", "ks_lam_over_phi", "ks_over_phi", "inv_phi", "sigma")
KP, KD, KS, LAM, KS_LAM_OVER_PHI, KS_OVER_PHI, INV_PHI, SIGMA = range(len(PACKED))
#: Entries per joint in :func:`pack_gains`'s G (a law's own parameters follow them).
PACKED_PER_JOINT = len(PACKED)


def pack_gains(gains) -> np.ndarray:
    """The parameters G of the study's laws, from :class:`~scara_pin.control.gains.Gains`:
    G = [kp, kd, ks, lam, Ks lam/phi, Ks/phi, 1/phi, sigma], n each (:data:`PACKED`; the
    constants of the hot path computed once)."""
    g = gains
    return np.concatenate((g.kp, g.kd, g.ks, g.lam, g.ks * g.lam / g.phi, g.ks / g.phi,
                           1.0 / g.phi, g.sigma))


@dataclass(frozen=True)
class Parameter:
    """A parameter a law declares beyond the study's six gains: one value per joint.

    name : as gains files, ``gain_scale`` and ``tune --param`` name it
    units : (on a revolute joint, on a prismatic joint), SI
    default : Gains -> (n,) values, the rule when the gains do not give it
    help : what it is, with its equation
    """

    name: str
    units: tuple[str, str]
    default: Callable = field(repr=False)
    help: str = ""


def parameter_offsets(parameters: tuple[Parameter, ...]) -> tuple[int, ...]:
    """The blocks of G at which a law's declared ``parameters`` sit, in their order, after
    the :data:`PACKED` gains (joint j's value of the k-th at G[offset_k * n + j])."""
    return tuple(PACKED_PER_JOINT + k for k in range(len(parameters)))


@dataclass(frozen=True)
class ControllerLaw:
    """One controller: its name, law, model term, gains, own parameters and looks.

    name : as runs, files and the CLI name it
    label : for figures and tables
    colour : a matplotlib colour
    equation : the law, for docs and reports
    law : the compiled law (a :class:`CompiledLaw`: a numba cfunc of LAW_SIGNATURE)
    model : the nominal model's term: "none", "gravity" (u + G(q)), "inverse-dynamics"
    stateful : the law carries a state x (its out[4] is integrated)
    gains_used : the :class:`~scara_pin.control.gains.Gains` fields the law reads
    pack : Gains -> G, the law's parameters (default :func:`pack_gains`); with
    ``feeds_friction``, (Gains, Friction or None) -> G
    acceleration_gains : kp [1/s^2] and kd [1/s] act through M (read by the gain rule)
    feeds_friction : the law feeds a nominal friction forward (its model of the plant's)
    parameters : the law's own :class:`Parameter` s, packed after the gains in this order
    (:func:`parameter_offsets`); a law with parameters packs with :func:`pack_gains`
    """

    name: str
    label: str
    colour: str
    equation: str
    law: object = field(repr=False)
    model: str = "none"
    stateful: bool = False
    gains_used: tuple[str, ...] = ("kp", "kd")
    pack: Callable = field(default=pack_gains, repr=False)
    acceleration_gains: bool = False
    feeds_friction: bool = False
    parameters: tuple[Parameter, ...] = ()

    def __post_init__(self) -> None:
        if self.model not in MODEL_TERMS:
            raise ValueError(f"{self.name}: model must be one of {', '.join(MODEL_TERMS)}")
        if self.parameters and (self.pack is not pack_gains or self.feeds_friction):
            raise ValueError(f"{self.name}: a law with its own parameters packs with "
                             "pack_gains (its parameters follow the gains)")
        if self.stateful and self.model == "inverse-dynamics":  # its law gives a, not u
            raise ValueError(f"{self.name}: an inverse-dynamics law carries no state")

    @property
    def address(self) -> int:
        """The law's machine address (the kernels call it through this)."""
        return self.law.address

    def with_parameters(self, gains):
        """``gains`` with each of this law's :attr:`parameters` it lacks set by the
        parameter's default rule; a parameter no law of this name declares is refused."""
        declared = {p.name for p in self.parameters}
        unknown = sorted(set(gains.extra_names) - declared)
        if unknown:
            raise ScaraPinError(f"the gains give {', '.join(unknown)}, which {self.name} does "
                                f"not take (its parameters: "
                                f"{', '.join(sorted(declared)) or 'none beyond the gains'})")
        missing = [p for p in self.parameters if p.name not in gains.extra_names]
        if not missing:
            return gains
        return gains.with_extra({p.name: p.default(gains) for p in missing})

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Every parameter the law reads: the gains it uses, then its own."""
        return (*self.gains_used, *(p.name for p in self.parameters))

    def reads(self, gains) -> dict[str, np.ndarray]:
        """What this law reads of ``gains`` (a :class:`~scara_pin.control.gains.Gains`
        mapping), by name: the gains it uses, then its own parameters (by their default
        rules where the gains do not give them); a parameter it does not take is refused
        (:meth:`with_parameters`)."""
        g = self.with_parameters(gains)
        return {k: g[k] for k in self.parameter_names}

    def packed_parameters(self, gains) -> np.ndarray:
        """The values of this law's :attr:`parameters` as G holds them after the gains."""
        g = self.with_parameters(gains)
        return np.concatenate([g.extra_value(p.name) for p in self.parameters]) \
            if self.parameters else np.zeros(0)

    def packed(self, gains, friction=None) -> np.ndarray:
        """The law's whole parameter vector G: its :attr:`pack` of the gains (and of the
        nominal ``friction`` for a law that feeds it forward), then its own parameters."""
        G = self.pack(gains, friction) if self.feeds_friction else self.pack(gains)
        return np.ascontiguousarray(np.concatenate((G, self.packed_parameters(gains))),
                                    dtype=float)

    @property
    def model_based(self) -> bool:
        """The law uses the nominal rigid-body model."""
        return self.model != "none"

    @property
    def model_code(self) -> int:
        return MODEL_TERMS[self.model]
