"""Figures of runs, in one place: matplotlib is imported here only (Agg backend).

- :func:`plot_runs`: runs of one robot and trajectory under several controllers,
  on one figure: joint errors, torques, task errors and the 3-D tool paths;
- :func:`plot_result`: one run as a new Figure (``SimulationResult.plot()``);
- :func:`plot_sweep` and :func:`plot_worst_runs`: a sweep's metrics per controller, and
  its worst runs (``SweepResults.plot()``, the sweep's ``figures/``);
- :func:`save_png` and :func:`render_png`: a figure written whole to a PNG file.
"""

from __future__ import annotations

import os
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..control import REGISTRY
from ..core.errors import ScaraPinError
from ..core.io import os_errors, write_file
from ..model.robot import joint_labels

#: Colours of the controllers, the same in every figure.
CONTROLLER_COLORS = {name: law.colour for name, law in REGISTRY.items()}
#: The dash of the first, second, ... run in one panel (the first drawn widest).
LINE_STYLES = ("-", "--", ":", "-.")
#: Fewest runs per group for which a sweep figure draws a box plot (else only points).
MIN_BOX_RUNS = 8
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
    # the bottom row taller: it holds the 3-D tool path
    axes = fig.subplots(3, cols, squeeze=False, gridspec_kw={"height_ratios": (1, 1, 1.4)})
    labels = result_joint_labels(results[0])
    forces = results[0].info.torque_units
    for i, r in enumerate(results):
        c = r.info.controller
        # a colour per controller and a dash per run: lines that coincide stay told apart
        style = {"color": CONTROLLER_COLORS.get(c), "lw": 0.9 + 0.5 * (len(results) - 1 - i),
                 "ls": LINE_STYLES[i % len(LINE_STYLES)], "label": c}
        e = r.e
        p, p_ref = r.task_positions()
        for j in range(n):
            axes[0, j].plot(r.t, e[:, j], **style)
            axes[1, j].plot(r.t, r.u[:, j], **style)
        for k in range(3):
            axes[2, k].plot(r.t, p_ref[:, k] - p[:, k], **style)
    for j in range(n):
        axes[0, j].set_title(f"error e{j + 1} = ref - q, {labels[j]}", fontsize=TITLE_PT)
        axes[1, j].set_title(f"torque u{j + 1} [{forces[j]}]",
                             fontsize=TITLE_PT)
    for j in range(n, cols):
        axes[0, j].remove()
        axes[1, j].remove()
    frame = results[0].info.task_frame
    for k, a in enumerate("xyz"):
        axes[2, k].set_title(f"task error {a} [m] ({frame} frame)", fontsize=TITLE_PT)
    for j in range(3, cols):
        axes[2, j].remove()
    ax3 = fig.add_subplot(axes[2, 0].get_gridspec()[2, cols - 1], projection="3d")
    paths = [r.task_positions()[0] for r in results]
    for r, p in zip(results, paths, strict=True):
        ax3.plot(*p.T, color=CONTROLLER_COLORS.get(r.info.controller), lw=1.0,
                 label=r.info.controller)
    p_ref = results[0].task_positions()[1]
    ax3.plot(*p_ref.T, "k--", lw=1.2, label="reference")
    equal_axes_3d(ax3, np.vstack([p_ref, *paths]))
    ax3.set_title("tool path [m], equal axes", fontsize=TITLE_PT)
    for set_label, a in ((ax3.set_xlabel, "x"), (ax3.set_ylabel, "y"), (ax3.set_zlabel, "z")):
        set_label(f"{a} [m]", fontsize=LABEL_PT - 1, labelpad=-2)
    ax3.tick_params(labelsize=TICK_PT - 2, pad=0)
    for row in range(3):
        for ax in axes[row]:
            if ax.figure is None or ax not in fig.axes:
                continue
            ax.set_xlabel("t [s]", fontsize=LABEL_PT)
            ax.tick_params(labelsize=TICK_PT)
            ax.set_title(ax.get_title() + power_of_ten(ax), fontsize=TITLE_PT)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=TICK_PT - 1)  # every panel: a reader matches its own lines
    ax3.legend(fontsize=TICK_PT - 1, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=TITLE_PT + 2)
    fig.tight_layout()


def power_of_ten(ax) -> str:
    """Label the y ticks of ``ax`` in units of 10^k when its data are below 0.01 or at
    least 1000 in magnitude (k from the largest), and return " (x 1e{k})" for its title:
    matplotlib's own "1e-3" above the axis sits over the title."""
    from matplotlib.ticker import FuncFormatter

    lo, hi = ax.dataLim.intervaly
    peak = max(abs(lo), abs(hi))
    if not np.isfinite(peak) or peak == 0.0 or 1e-2 <= peak < 1e3:
        return ""
    k = int(np.floor(np.log10(peak)))
    scale = 10.0**k
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v / scale:.3g}"))
    return f" (x 1e{k})"


def equal_axes_3d(ax, points: np.ndarray, *, ticks: int = 3,
                  smallest_m: float = 1e-3) -> None:
    """One scale on the three axes of a 3-D plot (a cube of the largest range of
    ``points`` (N, 3), at least ``smallest_m``, about their middle), with ``ticks`` ticks
    an axis: a circle looks round, and a millimetre off looks like a millimetre."""
    from matplotlib.ticker import MaxNLocator

    lo, hi = points.min(axis=0), points.max(axis=0)
    mid, half = (lo + hi) / 2, max(float((hi - lo).max()), smallest_m) / 2
    for k, axis in enumerate((ax.xaxis, ax.yaxis, ax.zaxis)):
        (ax.set_xlim, ax.set_ylim, ax.set_zlim)[k](mid[k] - half, mid[k] + half)
        axis.set_major_locator(MaxNLocator(ticks))
    ax.set_box_aspect((1, 1, 1))


def plot_result(result, *, frame: str | None = None):
    """One run as a new matplotlib Figure (joint errors, torques, task path)."""
    plt = pyplot()
    n = result.n_joints
    fig = plt.figure(figsize=(3.2 * max(n, 4), 8.5))
    plot_runs(fig, [result], title=f"{result.info.robot} / {result.info.trajectory} / "
              f"{result.info.controller} ({result.info.conventions} conventions)")
    return fig


def save_png(fig, path: Path, *, dpi: int = 100) -> None:
    """Write ``fig`` to ``path`` as PNG, whole or not at all, and close it."""
    with os_errors(Path(path).parent):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    try:
        write_file(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi,
                                                bbox_inches="tight"), overwrite=True)
    finally:
        pyplot().close(fig)


def render_png(path: Path, draw: Callable, *, size=(8, 5), dpi: int = 110) -> None:
    """Draw ``draw(fig)`` on a new figure of ``size`` [in] and save it to ``path``; a
    failure to draw is a ScaraPinError that names the file."""
    fig = pyplot().figure(figsize=size)
    try:
        draw(fig)
    except Exception as exc:
        pyplot().close(fig)
        raise ScaraPinError(f"figure {Path(path).stem!r} failed to render: {exc}") from exc
    save_png(fig, path, dpi=dpi)


def plot_sweep(sweep, *, metrics=(("contour_mean", "mean contour error"),
                                  ("yaw_rms", "RMS yaw error of the tool"))):
    """A new Figure of a sweep's metrics, one panel a metric (and a robot, where the
    metric's unit differs between robots), one column a controller: every run as a
    point, with a box plot where a controller has >= MIN_BOX_RUNS runs.

    ``sweep`` is a :class:`~scara_pin.sweeps.summary.SweepResults`.
    """
    panels = [(metric, label, robot, rows) for metric, label in metrics
              for robot, rows in sweep.groups(metric).items()]
    fig, axes = pyplot().subplots(1, len(panels), figsize=(5.5 * len(panels), 4.5),
                                  squeeze=False)
    for ax, (metric, label, robot, rows) in zip(axes[0], panels, strict=True):
        controllers = sorted({r["controller"] for r in rows})
        data = [[float(r[metric]) for r in rows if r["controller"] == c] for c in controllers]
        for k, values in enumerate(data):
            if len(values) >= MIN_BOX_RUNS:  # a distribution only where there are enough
                ax.boxplot([values], positions=[k], widths=0.5)
            ax.plot(np.full(len(values), k) + np.linspace(-0.15, 0.15, len(values)), values,
                    "o", ms=4, alpha=0.6, color="tab:blue")
        ax.set_xticks(range(len(controllers)), controllers, fontsize=LABEL_PT)
        ax.set_xlabel("controller", fontsize=LABEL_PT)
        if any(data) and all(v > 0 for vs in data for v in vs):
            ax.set_yscale("log")
        ax.set_ylabel(f"{label} [{sweep.unit(metric, robot)}]", fontsize=LABEL_PT)
        if robot is not None:
            ax.set_title(robot, fontsize=TITLE_PT)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"sweep '{sweep.name}': {len(sweep.ok_rows())} runs that finished (box "
                 f"plots where a controller has >= {MIN_BOX_RUNS})", fontsize=TITLE_PT)
    fig.tight_layout()
    return fig


def plot_worst_runs(sweep, *, metric: str = "contour_mean", count: int = 10):
    """A new Figure: the ``count`` runs with the largest ``metric`` (per robot where its
    unit differs between robots), labelled by the inputs that vary across the sweep."""
    groups = sweep.groups(metric)
    worst = {robot: sorted(rows, key=lambda r: -float(r[metric]))[:count]
             for robot, rows in groups.items()}
    height = sum(0.6 * len(w) + 1.5 for w in worst.values())
    fig, axes = pyplot().subplots(len(worst), 1, figsize=(11, height), squeeze=False)

    def show(v):
        return f"{v:.3g}" if isinstance(v, float) else str(v)

    for ax, (robot, rows) in zip(axes[:, 0], worst.items(), strict=True):
        inputs = [c for c in sweep.inputs if len({str(r[c]) for r in groups[robot]}) > 1]
        labels = ["\n".join(textwrap.wrap(", ".join(f"{c}={show(r[c])}" for c in inputs)
                                          or f"run {r['index']}", 60)) for r in rows]
        ax.barh(range(len(rows)), [float(r[metric]) for r in rows], color="tab:red")
        ax.set_yticks(range(len(rows)), labels, fontsize=TICK_PT)
        ax.invert_yaxis()
        if all(float(r[metric]) > 0 for r in rows):
            ax.set_xscale("log")
        ax.set_xlabel(f"{metric} [{sweep.unit(metric, robot)}]", fontsize=LABEL_PT)
        where = f" of {robot}" if robot is not None else ""
        ax.set_title(f"the {len(rows)} worst runs{where} by {metric}", fontsize=TITLE_PT)
    fig.tight_layout()
    return fig
