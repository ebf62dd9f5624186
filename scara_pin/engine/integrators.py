"""What the integrators need besides their steps (the steps are in the engine).

- The fixed-step schemes, ROS2 and RK4, are stepped by :mod:`scara_pin.engine.fixed_step`
  (one implementation of each, in :mod:`scara_pin.engine.kernels`).
- :func:`rk4_max_stable_step`: classical RK4 is explicit, stable only where
  |R(h lambda)| <= 1, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 (on the negative real
  axis, h |lambda| <= 2.785); the largest stable step for a set of eigenvalues.
- :func:`rk4_substeps`: the check simulate runs before RK4, on the closed loop's
  spectrum at t = 0.
- :func:`integrate_scipy`: ``solve_ivp`` (variable step, for verification).
- ``GAMMA``: ROS2's gamma = 1 + 1/sqrt(2) (Verwer, Spee, Blom & Hundsdorfer,
  SIAM J. Sci. Comput. 20, 1999).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..core.errors import ScaraPinError

GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


class DivergenceError(ScaraPinError):
    """The integration produced a non-finite or runaway state."""


def rk4_amplification(z: np.ndarray) -> np.ndarray:
    """|R(z)| of RK4, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24."""
    return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def rk4_max_stable_step(eigenvalues: np.ndarray) -> float:
    """Largest h with |R(h lambda)| <= 1 for every eigenvalue (bisection; inf if all are 0).

    Eigenvalues with Re > 0 (an unstable ODE) are ignored: no step makes them decay.
    """
    lam = np.asarray(eigenvalues, dtype=complex)
    lam = lam[(lam.real <= 0) & (np.abs(lam) > 0)]
    if lam.size == 0:
        return math.inf

    def stable(h: float) -> bool:
        return bool(np.all(rk4_amplification(h * lam) <= 1.0 + 1e-12))

    lo, hi = 0.0, 3.0 / np.abs(lam).max()
    while stable(hi):  # purely imaginary-dominated spectra can allow larger steps
        lo, hi = hi, 2 * hi
        if hi > 1e6:
            return math.inf
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


@dataclass(frozen=True)
class StepCheck:
    """RK4's stability check at t = 0: the closed loop's fastest eigenvalue [1/s], the
    largest stable RK4 step [s] (with a 0.9 margin) and the substeps per dt it chose."""

    fastest_eigenvalue: complex
    max_stable_step: float
    substeps: int

    def as_dict(self) -> dict:
        lam = self.fastest_eigenvalue
        return {"fastest_eigenvalue_1_per_s": [lam.real, lam.imag],
                "max_stable_step_s": self.max_stable_step if math.isfinite(
                    self.max_stable_step) else None,
                "substeps": self.substeps}


def rk4_substeps(loop, y0: np.ndarray, dt: float, max_substeps: int) -> StepCheck:
    """Substeps per dt that make RK4 stable for the closed-loop spectrum at t = 0.

    ``loop`` is a :class:`~scara_pin.engine.fixed_step.Engine` (its ``jacobian``). Raises
    ScaraPinError naming the step the problem needs when more than ``max_substeps``
    would be required.
    """
    eig = np.linalg.eigvals(loop.jacobian(0.0, y0))
    h_max = 0.9 * rk4_max_stable_step(eig)
    n = max(1, math.ceil(dt / h_max - 1e-12)) if math.isfinite(h_max) else 1
    fastest = complex(eig[np.argmax(np.abs(eig))])
    if n > max_substeps:
        raise ScaraPinError(
            f"RK4 is unstable at dt = {dt:.3g} s: the closed loop's fastest eigenvalue is "
            f"{fastest.real:.3g}{fastest.imag:+.3g}j 1/s, so RK4 needs dt <= {h_max:.3g} s "
            f"({n} substeps; the limit is {max_substeps}). Use integrator 'ros2' "
            "(L-stable), a smaller dt, or allow more substeps"
        )
    return StepCheck(fastest, h_max, n)


class _WallClockExceeded(Exception):
    def __init__(self, t: float) -> None:
        self.t = t


def integrate_scipy(loop, y0: np.ndarray, t_out: np.ndarray, *,
                    method: str = "Radau", rtol: float = 1e-5, atol: float = 1e-8,
                    max_wall_s: float = 180.0,
                    use_jacobian: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Variable-step reference with ``scipy.integrate.solve_ivp``, sampled at ``t_out``.

    ``loop`` is a :class:`~scara_pin.engine.fixed_step.Engine` (its ``rhs`` and
    ``jacobian``). The implicit methods get the
    analytic closed-loop Jacobian unless ``use_jacobian`` is False (then scipy
    differences f). For verification on smooth cases: raises ScaraPinError when it
    fails or runs longer than ``max_wall_s``.
    """
    methods = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
    if method not in methods:
        raise ScaraPinError(f"unknown solve_ivp method {method!r}: expected one of "
                            f"{', '.join(methods)}")
    for name, value in (("rtol", rtol), ("atol", atol), ("max_wall_s", max_wall_s)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value <= 0:
            raise ScaraPinError(f"scipy option {name} must be a finite number > 0, "
                                f"got {value!r}")
    deadline = time.perf_counter() + max_wall_s

    def fun(t, y):
        if time.perf_counter() > deadline:
            raise _WallClockExceeded(t)
        return loop.rhs(t, y)

    from scipy.integrate import solve_ivp  # with scipy.optimize: 0.3 s, for this path only

    implicit = method in ("Radau", "BDF", "LSODA")
    try:
        sol = solve_ivp(fun, (t_out[0], t_out[-1]), y0, method=method, t_eval=t_out,
                        jac=loop.jacobian if implicit and use_jacobian else None,
                        rtol=rtol, atol=atol)
    except _WallClockExceeded as stop:
        raise ScaraPinError(
            f"solve_ivp ({method}, rtol {rtol:g}) did not finish within {max_wall_s:g} s "
            f"of wall time (it reached t = {stop.t:.4g} s of {t_out[-1]:g} s)"
        ) from None
    if not sol.success:
        reached = f"{sol.t[-1]:.6g} s" if len(sol.t) else "its first output"
        raise DivergenceError(f"solve_ivp ({method}) failed before {reached}: "
                              f"{sol.message} (a discontinuous right-hand side, e.g. sign(dq) "
                              "friction, stops variable-step solvers: use a smooth friction "
                              "sign, smooth_eps / --smooth-friction)")
    return sol.t, sol.y.T
