"""The reference table the fixed-step engine reads: the joint reference precomputed at
every time a step asks for (right and left limits), and at any t for scipy's steps.
"""

from __future__ import annotations

import math

import numpy as np

from ..motion.trajectory import JointReference


class ReferenceTable:
    """The reference precomputed at every time the fixed-step scheme asks for.

    ``side = -1`` returns the left limit: a step's last stage must see the
    reference of the interval it closes, so that a held (piecewise constant)
    reference whose jumps fall on step boundaries is integrated exactly.
    """

    def __init__(self, reference: JointReference, h_table: float, t_end: float) -> None:
        n = int(math.ceil(t_end / h_table - 1e-9)) + 2
        self.h = h_table
        self.t = np.arange(n) * h_table
        self.reference = reference
        self.right = self._signals(self.t)
        if reference.mode == "published":
            self.left = self._signals(self.t, side=-1)
        else:
            self.left = self.right

    def _signals(self, t: np.ndarray, side: int = 1):
        """(qd, dqd, d qd/dt, d dqd/dt). A held reference is constant between its
        jumps, so its time rates are zero (its dqd is a sampled signal, not d qd/dt)."""
        qd, dqd, ddqd = self.reference.evaluate(t, side)
        if self.reference.mode == "published":
            return qd, dqd, np.zeros_like(qd), np.zeros_like(qd)
        return qd, dqd, dqd, ddqd

    def many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(qd, dqd) at times t (N,), from the table when t lies on its grid."""
        i = np.rint(t / self.h).astype(int)
        if len(t) and i.max() < len(self.t) and np.allclose(self.t[i], t, rtol=0,
                                                            atol=1e-9 * self.h):
            return self.right[0][i], self.right[1][i]
        qd, dqd, _ = self.reference.evaluate(t)
        return qd, dqd

    def __call__(self, t: float, side: int = 1):
        """(qd, dqd, d qd/dt, d dqd/dt) at t, each (n,)."""
        i = int(t / self.h + 0.5)
        if i < len(self.t) and abs(self.t[i] - t) <= 1e-9 * self.h:
            table = self.right if side > 0 else self.left
            return table[0][i], table[1][i], table[2][i], table[3][i]
        return tuple(x[0] for x in self._signals(np.array([t]), side))
