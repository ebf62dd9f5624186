"""A still of an animation: the robots' kinematic chains at a few instants of their runs,
with the reference and the actual tool paths, drawn by matplotlib in 3-D (a picture to
put beside the link to the Meshcat animation, in the same colours and placement).

The chain is the polyline through the origins of the robot's joint frames and its tool
frame, by Pinocchio's forward kinematics (``framesForwardKinematics``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from matplotlib.ticker import MaxNLocator

from ..model.robot import Robot
from .scene import ACTUAL_COLOR, REFERENCE_COLOR, ViewItem

#: The instants drawn, as fractions of each run's duration; the last is solid, the
#: earlier ones fade.
INSTANTS = (0.0, 0.5, 1.0)


def _hex(rgb: int) -> str:
    return f"#{rgb:06x}"


def chain_points(robot: Robot, q: np.ndarray) -> np.ndarray:
    """(n_joints + 2, 3) the base, each joint frame's origin and the tool frame [m]."""
    m, d = robot.model, robot.fresh_data()
    pin.framesForwardKinematics(m, d, np.asarray(q, dtype=float))
    joints = [d.oMi[i].translation for i in range(1, m.njoints)]
    return np.array([np.zeros(3), *joints, d.oMf[robot.ee_frame_id].translation])


def draw_still(fig, items: Sequence[ViewItem], *, instants: Sequence[float] = INSTANTS,
               title: str = "") -> None:
    """One 3-D panel on ``fig``: every item's chain at ``instants`` (fractions of its run),
    its reference path (blue) and its actual tool path (red), placed at its offset, with a
    legend that names each."""
    ax = fig.add_subplot(projection="3d")
    for item in items:
        r, off = item.result, np.asarray(item.offset, dtype=float)
        ax.plot(*(r.p_ref + off).T, color=_hex(REFERENCE_COLOR), lw=2.5,
                label="reference path" if item is items[0] else None)
        ax.plot(*(r.p + off).T, color=_hex(ACTUAL_COLOR), lw=1.2, ls="--",
                label="actual tool path" if item is items[0] else None)
        for k, f in enumerate(instants):
            i = int(round(f * (len(r.t) - 1)))
            pts = chain_points(item.robot, r.q[i]) + off
            alpha = 0.25 + 0.75 * (k + 1) / len(instants)
            ax.plot(*pts.T, "-o", color="0.25", alpha=alpha, ms=3, lw=2,
                    label=(f"arm at t = {r.t[i]:.2g} s" if item is items[0] else None))
        top = chain_points(item.robot, r.q[0])[:, 2].max() + off[2]
        ax.text(off[0], off[1], top + 0.08,
                f"{item.robot.name} ({r.info.controller})", ha="center", fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.set_aspect("equal")
    ax.view_init(elev=22, azim=-35)
    ax.legend(loc="upper left", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)


__all__ = ["INSTANTS", "chain_points", "draw_still"]
