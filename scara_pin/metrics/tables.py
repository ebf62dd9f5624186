"""The result tables of the study's layout (its Tables 5.4-5.16) and the extra metrics,
one row per run: columns with their units, computed from :mod:`scara_pin.metrics.tracking`."""

from __future__ import annotations

from collections.abc import Sequence

from ..sim.result import SimulationResult
from .tracking import chattering, contour_error, joint_error, task_error, task_rms, torque

AXES = ("x", "y", "z")


def _controller_rows(results, metric, stats: tuple[str, str], names: list[str],
                     units: list[str]):
    """One row per run: its controller, then ``metric(run)[stat]`` for both ``stats``;
    returns (columns with units, rows, units)."""
    rows = [[r.info.controller, *(float(x) for k in stats for x in metric(r)[k])]
            for r in results]
    cols = ["controller", *(f"{n} [{u}]" for n, u in zip(names, units, strict=True))]
    return cols, rows, [None, *units]


def joint_error_rows(results: Sequence[SimulationResult]):
    """The study's layout: per run, mean and SD of e per joint [rad or m]."""
    n, u = results[0].n_joints, list(results[0].info.joint_units)
    names = [f"mean e{j}" for j in range(1, n + 1)] + [f"SD e{j}" for j in range(1, n + 1)]
    return _controller_rows(results, joint_error, ("mean", "sd"), names, u + u)


def torque_rows(results: Sequence[SimulationResult]):
    """Per run: signed max of u (as published) and peak |u| per joint [N m or N]."""
    n, u = results[0].n_joints, list(results[0].info.torque_units)
    names = [f"max u{j}" for j in range(1, n + 1)] + [f"peak |u{j}|" for j in range(1, n + 1)]
    return _controller_rows(results, torque, ("max", "peak_abs"), names, u + u)


def task_error_rows(results: Sequence[SimulationResult]):
    """Per run: mean and SD of FK(q_ref) - FK(q) per axis, in the run's task frame [m]."""
    names = [f"mean e{a}" for a in AXES] + [f"SD e{a}" for a in AXES]
    return _controller_rows(results, task_error, ("mean", "sd"), names, ["m"] * 6)


def extra_rows(results: Sequence[SimulationResult]):
    """Per run: contour error [m], RMS task error [m], and per joint the mean |u| and the
    chattering (total variation per second of u in 5 ms bin means) in the joint's units."""
    first = results[0]
    tu = first.info.torque_units
    n = first.n_joints
    cols = ["robot", "trajectory", "controller", "contour mean [m]", "contour max [m]",
            "RMS task error [m]",
            *(f"mean |u{j + 1}| [{tu[j]}]" for j in range(n)),
            *(f"chattering u{j + 1} [{tu[j]}/s]" for j in range(n))]
    units = [None, None, None, "m", "m", "m", *tu, *(f"{u}/s" for u in tu)]
    rows = []
    for r in results:
        c = contour_error(r)
        rms = task_rms(r)
        rows.append([r.info.robot, r.info.trajectory, r.info.controller, c["mean"], c["max"],
                     rms, *map(float, torque(r)["mean_abs"]), *map(float, chattering(r))])
    return cols, rows, units
