"""Figures of runs, in one place: matplotlib is imported here only (Agg backend).

- :func:`plot_runs`: runs of one robot and trajectory under several controllers,
  on one figure: joint errors, torques, task errors and the 3-D tool paths;
- :func:`plot_result`: one run as a new Figure (``SimulationResult.plot()``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from ..model import joint_labels

#: Colours of the controllers, the same in every figure.
CONTROLLER_COLORS = {"pd": "tab:red", "pd-smc": "tab:blue", "apd-smc": "tab:green",
                     "pd-gravity": "tab:purple", "computed-torque": "tab:orange"}
#: Font sizes of panel titles, axis labels and ticks [pt].
TITLE_PT, LABEL_PT, TICK_PT = 10, 9, 8


def pyplot():
    """matplotlib.pyplot with the Agg backend unless one was chosen already."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
            matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def result_joint_labels(result) -> list[str]:
    """'theta1 [rad]', 'd2 [m]', ... for the joints of a run (:func:`model.joint_labels`)."""
    info = result.info
    return joint_labels(info.robot, info.joint_names, info.joint_units)


def plot_runs(fig, results: Sequence, *, title: str = "") -> None:
    """Rows of panels for runs of one robot and trajectory under several controllers:
    joint errors, control torques, and task-space errors (x, y, z) beside the 3-D tool
    paths (reference dashed, drawn last so that it stays visible)."""
    n = results[0].n_joints
    cols = max(n, 4)
    axes = fig.subplots(3, cols, squeeze=False)
    labels = result_joint_labels(results[0])
    units = results[0].info.joint_units
    for r in results:
        c = r.info.controller
        color = CONTROLLER_COLORS.get(c)
        e = r.e
        p, p_ref = r.task_positions()
        for j in range(n):
            axes[0, j].plot(r.t, e[:, j], color=color, lw=0.9, label=c)
            axes[1, j].plot(r.t, r.u[:, j], color=color, lw=0.9, label=c)
        for k in range(3):
            axes[2, k].plot(r.t, p_ref[:, k] - p[:, k], color=color, lw=0.9, label=c)
    for j in range(n):
        axes[0, j].set_title(f"error e{j + 1} = ref - q, {labels[j]}", fontsize=TITLE_PT)
        axes[1, j].set_title(f"torque u{j + 1} [{'N' if units[j] == 'm' else 'N m'}]",
                             fontsize=TITLE_PT)
    for j in range(n, cols):
        axes[0, j].remove()
        axes[1, j].remove()
    frame = results[0].info.task_frame
    for k, a in enumerate("xyz"):
        axes[2, k].set_title(f"task error {a} [m] ({frame} frame)", fontsize=TITLE_PT)
    for j in range(3, cols):
        axes[2, j].remove()
    ax3 = fig.add_subplot(3, cols, 3 * cols, projection="3d")
    for r in results:
        ax3.plot(*r.task_positions()[0].T, color=CONTROLLER_COLORS.get(r.info.controller),
                 lw=1.0, label=r.info.controller)
    ax3.plot(*results[0].task_positions()[1].T, "k--", lw=1.2, label="reference")
    ax3.set_title("tool path [m]", fontsize=TITLE_PT)
    for set_label, a in ((ax3.set_xlabel, "x"), (ax3.set_ylabel, "y"), (ax3.set_zlabel, "z")):
        set_label(f"{a} [m]", fontsize=LABEL_PT)
    ax3.tick_params(labelsize=TICK_PT - 1)
    for row in range(3):
        for ax in axes[row]:
            if ax.figure is None or ax not in fig.axes:
                continue
            ax.set_xlabel("t [s]", fontsize=LABEL_PT)
            ax.tick_params(labelsize=TICK_PT)
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=TICK_PT)
    if title:
        fig.suptitle(title, fontsize=TITLE_PT + 2)
    fig.tight_layout()


def plot_result(result, *, frame: str | None = None):
    """One run as a new matplotlib Figure (joint errors, torques, task path)."""
    plt = pyplot()
    n = result.n_joints
    fig = plt.figure(figsize=(3.2 * max(n, 4), 8.5))
    plot_runs(fig, [result], title=f"{result.info.robot} / {result.info.trajectory} / "
              f"{result.info.controller} ({result.info.conventions} conventions)")
    return fig
