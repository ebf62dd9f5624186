"""The controllers: one module each, registered here (the one list to extend).

Each module defines ``CONTROLLER``, a :class:`~scara_pin.control.law.ControllerLaw`:
its compiled law and partials, its state, its gains and its own parameters, its colour
and label. Everything else (the engine, scipy's right-hand side, results, sweeps, tune,
the report) reads them from :data:`REGISTRY`.
"""

from __future__ import annotations

import ctypes

import numpy as np

from ..core.errors import ScaraPinError
from ..core.validation import suggestion
from . import apd_smc, computed_torque, pd, pd_gravity, pd_gravity_ff, pd_smc, pid
from .gains import GAIN_NAMES
from .law import LAW_OUTPUTS, ControllerLaw

#: name -> ControllerLaw, in the order tables list them.
REGISTRY: dict[str, ControllerLaw] = {m.CONTROLLER.name: m.CONTROLLER for m in (
    pd, pd_smc, apd_smc, pd_gravity, computed_torque, pd_gravity_ff, pid)}
#: Every gain a run can scale or tune: the six gains, then each law's own parameters.
PARAMETER_NAMES: tuple[str, ...] = GAIN_NAMES + tuple(dict.fromkeys(
    p.name for c in REGISTRY.values() for p in c.parameters))


def get(name: str) -> ControllerLaw:
    """The controller called ``name``; a clear error naming the known ones otherwise."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise ScaraPinError(f"unknown controller {name!r}{suggestion(name, REGISTRY)}: "
                            "expected one of "
                            f"{', '.join(REGISTRY)}") from None


def evaluate(name: str, gains, e, de, x=None, vd=None,
             friction=None) -> dict[str, np.ndarray]:
    """The compiled law of controller ``name`` at errors e, de (n,), state x and reference
    velocity vd (zeros by default), as the engine sees it: u (or the feedback
    acceleration of an inverse-dynamics law) and its partials, without the model term
    or a torque limit (``friction``: what a law that feeds friction forward assumes; None,
    its module's nominal). Keys: u, du_de, du_dde, du_dx, dx_dt, dxdot_de, dxdot_dde."""
    c = get(name)
    e = np.ascontiguousarray(e, dtype=float)
    n = e.size
    z = np.zeros(n)
    de = np.ascontiguousarray(de, dtype=float)
    x = z if x is None else np.ascontiguousarray(x, dtype=float)
    vd = z if vd is None else np.ascontiguousarray(vd, dtype=float)
    G = c.packed(gains, friction)
    out = np.zeros(LAW_OUTPUTS)
    res = np.zeros((LAW_OUTPUTS, n))
    call = c.law.ctypes
    g_ptr, out_ptr = (a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in (G, out))
    for j in range(n):
        call(g_ptr, n, j, e[j], de[j], x[j], vd[j], out_ptr)
        res[:, j] = out
    keys = ("u", "du_de", "du_dde", "du_dx", "dx_dt", "dxdot_de", "dxdot_dde")
    return dict(zip(keys, res, strict=True))


__all__ = ["PARAMETER_NAMES", "REGISTRY", "ControllerLaw", "evaluate", "get"]
