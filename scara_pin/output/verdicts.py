"""The report's comparisons, computed from its tables by column name.

Each function takes :class:`~scara_pin.output.document.Table` objects and the names of
the columns it compares, so a section's conclusions never depend on column positions,
and each can be tested on a small table whose answer is known.
"""

from __future__ import annotations

import numpy as np

from .document import Table

#: The columns of the report's tables that its comparisons read, by name.
RMS, YAW, ENERGY = "RMS task error [m]", "RMS yaw error [rad]", "energy [J]"
SLIDER, BASE = "peak |u| slider [N]", "peak |u| base [N m]"
MISSED, CHANGE, RATE = "joints missing their reference", "change [m]", "control rate [Hz]"
VARIANT, STANDARD = "rprr", "rrpr"


def wins(table: Table, metric: str, *, over: str, a: str, b: str, per: str, each: str,
         fine: bool = False) -> dict:
    """For each value of the column ``per`` (e.g. each controller), on how many values of
    the column ``each`` (e.g. the trajectories) the row of ``over`` = ``a`` (a robot) has
    a lower ``metric`` than the row of ``b``."""
    return {p: sum(table.value(metric, fine=fine, **{over: a, per: p, each: v})
                   < table.value(metric, fine=fine, **{over: b, per: p, each: v})
                   for v in dict.fromkeys(table.column(each)))
            for p in dict.fromkeys(table.column(per))}


def total(table: Table, column: str, **where) -> float:
    """The sum of ``column`` over the rows ``where`` picks."""
    return float(np.sum(table.column(column, **where)))


def peak(table: Table, column: str, **where) -> float:
    """The largest value of ``column`` over the rows ``where`` picks."""
    return float(np.max(table.column(column, **where)))


def ranking(table: Table, metric: str, *, by: str, **where) -> list[tuple[str, float]]:
    """The values of the column ``by`` (e.g. controllers) sorted by the mean of ``metric``
    over the rows ``where`` picks, lowest first, with their means."""
    means = {k: float(np.mean(table.column(metric, **where, **{by: k})))
             for k in dict.fromkeys(table.column(by, **where))}
    return sorted(means.items(), key=lambda kv: kv[1])


def larger_change(table: Table, change: str, *, over: str, a: str, b: str,
                  per: str) -> list:
    """The values of ``per`` (e.g. controllers) under which ``a``'s |change| exceeds
    ``b``'s (e.g. which robot a payload moves more)."""
    return [p for p in dict.fromkeys(table.column(per))
            if abs(table.value(change, **{over: a, per: p}))
            > abs(table.value(change, **{over: b, per: p}))]


def best(table: Table, metric: str, **where) -> dict | None:
    """The row with the lowest ``metric`` among those ``where`` picks (rows whose metric
    is None, e.g. a diverged run, are skipped); None if none is left."""
    rows = [r for r in table.records(**where) if r[metric] is not None]
    return min(rows, key=lambda r: r[metric]) if rows else None


def robot_verdict(tracking: Table, payload: Table, *, fine: bool = False) -> dict:
    """What the robot comparison says, from fair_tracking and fair_payload: per
    controller the paths on which the variant tracks better, their total and the pairs,
    the energy and slider peaks of each robot, and the controllers under which a payload
    moves the variant's error more."""
    better = wins(tracking, RMS, over="robot", a=VARIANT, b=STANDARD, per="controller",
                  each="trajectory", fine=fine)
    paths = len(dict.fromkeys(tracking.column("trajectory")))
    return {"better": better, "wins": sum(better.values()), "total": paths * len(better),
            "energy": {r: total(tracking, ENERGY, robot=r) for r in (VARIANT, STANDARD)},
            "slider": {r: peak(tracking, SLIDER, robot=r) for r in (VARIANT, STANDARD)},
            "payload_worse": larger_change(payload, CHANGE, over="robot", a=VARIANT,
                                           b=STANDARD, per="controller")}


def controller_costs(tracking: Table, robot: str) -> list[tuple[str, float, float, float]]:
    """The controllers on ``robot`` ranked by mean RMS task error: (controller, mean RMS
    [m], mean energy [J], the base joint's largest peak torque [N m])."""
    out = []
    for c, rms in ranking(tracking, RMS, by="controller", robot=robot):
        energies = tracking.column(ENERGY, robot=robot, controller=c)
        out.append((c, rms, sum(energies) / len(energies),
                    peak(tracking, BASE, robot=robot, controller=c)))
    return out


__all__ = ["best", "controller_costs", "larger_change", "peak", "ranking", "robot_verdict",
           "total", "wins"]
