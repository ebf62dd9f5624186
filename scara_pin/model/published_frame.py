"""The two task frames: the URDF's and the published code's.

The URDF frame has +z joint axes and links along +x at q = 0. The published MATLAB
code measures theta1 from +y (x = L3 sin(t1 + t3) + L1 sin t1, y = L3 cos(t1 + t3) +
L1 cos t1, IK with ``atan2(x, y)``). The two frames differ by the reflection that swaps
x and y, and this module is that one mapping. Joint angles are the same in both
frames, so points given in the published frame map to the published joint references
exactly, with the published signs.
"""

from __future__ import annotations

import numpy as np


def to_published_frame(p) -> np.ndarray:
    """Map points (..., 3) from the URDF frame to the published code's frame (swap x, y).

    p : (..., 3) points or vectors in the URDF frame [m]
    """
    p = np.array(p, dtype=float)
    p[..., [0, 1]] = p[..., [1, 0]]
    return p


def from_published_frame(p) -> np.ndarray:
    """Map points (..., 3) from the published code's frame to the URDF frame (swap x, y).

    The reflection is its own inverse.
    p : (..., 3) points or vectors in the code's frame [m]
    """
    return to_published_frame(p)
