"""Input checks shared by the public API: shapes, finiteness, names.

Every public function that takes arrays passes them through here, so a wrong
shape or a NaN gives one clear :class:`~scara_pin.errors.ScaraPinError` at the
boundary instead of a traceback from inside Pinocchio or a silent NaN result.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from .errors import ScaraPinError

#: The dtype object of float64 (compared with ``is`` on fast paths).
FLOAT64 = np.dtype(np.float64)


def as_state(x, n: int, name: str) -> np.ndarray:
    """``x`` as a float array of shape (n,) or (N, n); raise on anything else or non-finite.

    The single-vector path is kept cheap (it sits in front of every dynamics call).
    """
    a = x if type(x) is np.ndarray and x.dtype is FLOAT64 else np.asarray(x, dtype=float)
    shape = a.shape
    if shape == (n,):
        if not math.isfinite(sum(a.tolist())):
            raise ScaraPinError(f"{name} contains NaN or inf: {a.tolist()}")
        return a
    if a.ndim == 2 and shape[1] == n:
        if not np.isfinite(a).all():
            rows = np.flatnonzero(~np.isfinite(a).all(axis=1))
            raise ScaraPinError(f"{name} contains NaN or inf in row(s) {rows[:5].tolist()}")
        return a
    raise ScaraPinError(f"{name} must have shape ({n},) or (N, {n}), got {shape}")


def as_vector(x, n: int, name: str) -> np.ndarray:
    """``x`` as a finite float vector of shape (n,)."""
    a = as_state(x, n, name)
    if a.ndim != 1:
        raise ScaraPinError(f"{name} must have shape ({n},), got {a.shape}")
    return a


def same_batch(name_a: str, a: np.ndarray, name_b: str, b: np.ndarray) -> None:
    """Raise unless two state arrays are both single vectors or batches of one length."""
    if a.shape != b.shape:
        raise ScaraPinError(f"{name_a} and {name_b} must have the same shape, "
                            f"got {a.shape} and {b.shape}")


def positive(value: float, name: str, *, allow_zero: bool = False) -> float:
    """``value`` as a finite float > 0 (or >= 0)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ScaraPinError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ScaraPinError(f"{name} must be a finite number {bound}, got {value!r}")
    return v


def choice(value: str, options: Iterable[str], what: str) -> str:
    """``value`` if it is one of ``options``; otherwise an error that lists them."""
    options = tuple(options)
    if value not in options:
        raise ScaraPinError(f"unknown {what} {value!r}: expected one of {', '.join(options)}")
    return value
