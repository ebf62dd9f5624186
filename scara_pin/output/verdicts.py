"""The report's comparisons, computed from its tables by column name.

Each function takes :class:`~scara_pin.output.document.Table` objects and the names of
the columns it compares, so a section's conclusions never depend on column positions,
and each can be tested on a small table whose answer is known.
"""

from __future__ import annotations

import numpy as np

from .document import Table


def wins(table: Table, metric: str, *, over: str, a: str, b: str, per: str,
         items: list, fine: bool = False) -> dict:
    """For each value of the column ``per`` (e.g. each controller), how many rows of
    ``over`` (e.g. robot) ``a`` has a lower ``metric`` than ``b``, matched on every other
    label in ``items`` (e.g. the trajectories: ``items = [("trajectory", t), ...]``)."""
    out = {}
    for p in dict.fromkeys(table.column(per)):
        out[p] = sum(table.value(metric, fine=fine, **{over: a, per: p, key: v})
                     < table.value(metric, fine=fine, **{over: b, per: p, key: v})
                     for key, v in items)
    return out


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


__all__ = ["best", "larger_change", "peak", "ranking", "total", "wins"]
