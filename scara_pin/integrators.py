"""Fixed-step integrators for stiff closed loops, and their stability check.

- :func:`rk4_step`: classical 4th-order Runge-Kutta. Explicit: stable only where
  |R(h lambda)| <= 1, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 (on the negative real
  axis, h |lambda| <= 2.785). :func:`rk4_max_stable_step` finds the largest
  stable step for a set of eigenvalues.
- :func:`ros2_step`: the 2-stage L-stable linearly implicit Rosenbrock method
  ROS2 (Verwer, Spee, Blom & Hundsdorfer, SIAM J. Sci. Comput. 20, 1999),
  second order, gamma = 1 + 1/sqrt(2):
  W = I - gamma h J,  W k1 = f(t, y) + gamma h f_t,
  W k2 = f(t + h, y + h k1) - 2 k1 - gamma h f_t,  y+ = y + h (1.5 k1 + 0.5 k2).
  One Jacobian and one LU factorisation per step; f_t (the explicit time
  derivative) is ROS2 on the autonomous system [y, t].
- :func:`integrate_fixed`: a fixed-step loop that stops with a clear error when
  the state diverges.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from .params import ScaraPinError

GAMMA = 1.0 + 1.0 / math.sqrt(2.0)
METHODS = ("ros2", "rk4")


class DivergenceError(ScaraPinError):
    """The integration produced a non-finite or runaway state."""


def rk4_step(f: Callable, t: float, y: np.ndarray, h: float, jac=None) -> np.ndarray:
    """One classical RK4 step of dy/dt = f(t, y)."""
    k1 = f(t, y)
    k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = f(t + h, y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def ros2_step(f: Callable, t: float, y: np.ndarray, h: float, jac: Callable,
              dfdt: Callable | None = None) -> np.ndarray:
    """One ROS2 step of dy/dt = f(t, y) with Jacobian ``jac(t, y)`` (see module doc).

    For a non-autonomous f, ``dfdt(t, y)`` (the explicit time derivative) keeps the
    method second order and L-stable: it is ROS2 applied to the autonomous system
    [y, t], i.e. W k1 = f + gamma h f_t and W k2 = f(t + h, y + h k1) - 2 k1 - gamma h f_t.
    Without it the stiff error is O(h) in the driving term's rate.
    """
    c = GAMMA * h
    W = np.eye(len(y)) - c * jac(t, y)
    lu = lu_factor(W, check_finite=False)
    ft = c * dfdt(t, y) if dfdt is not None else 0.0
    k1 = lu_solve(lu, f(t, y) + ft, check_finite=False)
    k2 = lu_solve(lu, f(t + h, y + h * k1) - 2.0 * k1 - ft, check_finite=False)
    return y + h * (1.5 * k1 + 0.5 * k2)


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


def stepper(method: str, f: Callable, jac: Callable | None = None,
            dfdt: Callable | None = None) -> Callable:
    """``step(t, y, h) -> y_next`` for ``method`` ("ros2" needs ``jac``; ``dfdt`` optional)."""
    if method not in METHODS:
        raise ScaraPinError(f"unknown integrator {method!r}: expected one of {', '.join(METHODS)}")
    if method == "rk4":
        return lambda t, y, h: rk4_step(f, t, y, h)
    if jac is None:
        raise ScaraPinError("ros2 needs the Jacobian jac(t, y)")
    return lambda t, y, h: ros2_step(f, t, y, h, jac, dfdt)


def integrate_fixed(
    step: Callable, t0: float, y0: np.ndarray, h: float, n_steps: int, *,
    substeps: int = 1, store_every: int = 1, limit: float = 1e8,
    names: list[str] | None = None, label: str = "",
    progress: Callable[[float], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate with ``n_steps`` fixed steps of ``h`` (each split into ``substeps``)
    of ``step(t, y, h) -> y_next`` (see :func:`stepper`).

    Returns (t, Y): the times and states every ``store_every`` steps (time-first).
    Raises DivergenceError naming the time and the state component (by ``names``)
    when a state becomes non-finite or exceeds ``limit`` in magnitude.
    """
    n_out = n_steps // store_every + 1
    Y = np.empty((n_out, len(y0)))
    T = np.empty(n_out)
    y = np.array(y0, dtype=float)
    Y[0], T[0] = y, t0
    hs = h / substeps
    k_out = 1
    report = max(1, n_steps // 50)
    isfinite = math.isfinite
    for k in range(n_steps):
        t = t0 + k * h
        for j in range(substeps):
            y = step(t + j * hs, y, hs)
        values = y.tolist()
        if not isfinite(sum(values)) or max(map(abs, values)) > limit:
            bad = ~np.isfinite(y) | (np.abs(y) > limit)
            i = int(np.argmax(bad))
            what = names[i] if names else f"state {i}"
            if label == "ros2":
                advice = "check the plant, the gains and the friction model, or try a smaller step"
            elif label.startswith("sampled-data"):
                advice = ("the controller rate is too low for these gains: raise the rate or "
                          "lower the gains (a zero-order hold destabilises stiff loops)")
            else:
                advice = "use a smaller step or the implicit 'ros2' scheme"
            raise DivergenceError(
                f"integration diverged at t = {t + h:.6g} s: {what} = {y[i]:.3g} "
                f"({label or 'fixed step'}, step {h:.3g} s); {advice}"
            )
        if (k + 1) % store_every == 0:
            Y[k_out], T[k_out] = y, t0 + (k + 1) * h
            k_out += 1
        if progress is not None and (k + 1) % report == 0:
            progress((k + 1) / n_steps)
    return T[:k_out], Y[:k_out]
