"""The study's published figures against ours, each with a cause computed from runs.

For each figure of :mod:`scara_pin.study.published`, ``ours`` is the same quantity of our run of
the study's setup (published conventions, the variant) at the default step, and the
cause is the first of :data:`CAUSES` that a computation supports:

- ``reproduced``: ours within :data:`TOLERANCE` (5 %) of the published value;
- ``a post-processing error in the study``: a task-space figure equals (within 5 %) a
  quantity that is not an error: the mean or SD of the reference coordinate, or the
  circle's radius;
- ``the study's model``: the same run with the appendix code's closed-form M, C, G as
  the plant (its errors: section 2) gives the published value within 5 %;
- ``another signal or another case``: another quantity of the same run (for a torque:
  peak ``|u|``, -min u, max of u - tau_hat, max tau_hat, max of the friction torque; for
  an error: mean ``|e|``, RMS, max ``|e|``, the SD for the mean and the reverse) or the
  same quantity of the same controller on the other path of the same shape (linear I and
  II, circle I and II: :data:`SIBLING`) is within 5 %; named;
- ``not converged in the study``: an error figure whose difference from ours is below
  the absolute tolerance the study's ode15s ran with (AbsTol = 1e-3 on every state),
  so its solver did not resolve it;
- ``unexplained``: none of these; the row says what was tried.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..metrics.tracking import joint_error, task_error, torque
from ..motion.trajectory import STUDY_TRAJECTORIES, CircularPath
from ..sim.result import SimulationResult
from .published import AXES, Figure, figures

#: Relative difference within which a figure counts as equal.
TOLERANCE = 0.05
#: The study's solver tolerance: ode15s with AbsTol = 1e-3 on every state (appendix code).
STUDY_ABS_TOL = 1e-3
#: Circle I and II exchanged (hypothesis 1: the circle tables may be exchanged).
CIRCLES_EXCHANGED = {"circle-1": "circle-2", "circle-2": "circle-1"}
#: The other path of the same shape, the one case a table could have been exchanged with.
SIBLING = {"linear-1": "linear-2", "linear-2": "linear-1", "circle-1": "circle-2",
           "circle-2": "circle-1"}
CAUSES = ("reproduced", "a post-processing error in the study", "the study's model",
          "another signal or another case", "not converged in the study", "unexplained")


def rel_diff(ours: float, published: float) -> float:
    """``(ours - published) / |published|``; inf for a published 0 with ours not 0."""
    if published == 0:
        return 0.0 if ours == 0 else float(np.inf) * np.sign(ours)
    return (ours - published) / abs(published)


def close(value: float, published: float) -> bool:
    """Within :data:`TOLERANCE` of the published value (a printed 0 matches
    ``|x| < 5e-5``, half its last printed digit)."""
    if published == 0:
        return abs(value) < 5e-5
    return abs(value - published) <= TOLERANCE * abs(published)


def value_of(fig: Figure, run: SimulationResult) -> float:
    """The quantity ``fig`` prints, of ``run`` (our definition: the study's code's)."""
    if fig.kind == "torque":
        return float(torque(run)["max"][fig.index - 1])
    if fig.kind == "joint error":
        stats = joint_error(run)
        return float(stats["mean" if fig.quantity == "mean" else "sd"][fig.index - 1])
    stats = task_error(run)
    return float(stats["mean" if fig.quantity == "mean" else "sd"][AXES.index(fig.index)])


def signals(fig: Figure, run: SimulationResult) -> dict[str, float]:
    """Other quantities of the same run that a printed figure could be."""
    if fig.kind == "torque":
        j = fig.index - 1
        u, tau_hat, f = run.u[:, j], run.tau_hat[:, j], run.friction[:, j]
        return {"peak |u|": float(np.abs(u).max()), "-min u": float(-u.min()),
                "max of u - tau_hat": float((u - tau_hat).max()),
                "max tau_hat": float(tau_hat.max()), "max friction torque": float(f.max()),
                "peak |friction torque|": float(np.abs(f).max())}
    if fig.kind == "joint error":
        e = (run.q_ref - run.q)[:, fig.index - 1]
    else:
        p, p_ref = run.task_positions()
        e = (p_ref - p)[:, AXES.index(fig.index)]
    other = "SD" if fig.quantity == "mean" else "mean"
    return {"mean |e|": float(np.abs(e).mean()), "RMS e": float(np.sqrt(np.mean(e**2))),
            "max |e|": float(np.abs(e).max()),
            f"the {other}": float(e.std() if other == "SD" else e.mean())}


def not_errors(fig: Figure, run: SimulationResult) -> dict[str, float]:
    """Quantities of a task-space figure's run that are not errors: the reference
    coordinate's mean and SD, and the circle's radius."""
    if fig.kind != "task error":
        return {}
    p_ref = run.task_positions()[1][:, AXES.index(fig.index)]
    out = {f"the mean of {fig.index}_d": float(p_ref.mean()),
           f"the SD of {fig.index}_d": float(p_ref.std())}
    path = STUDY_TRAJECTORIES[fig.trajectory].path
    if isinstance(path, CircularPath):
        out["the circle's radius"] = float(path.radius)
    return out


@dataclass(frozen=True)
class Row:
    """One figure: published, ours (default step and dt/4), the cause and its evidence."""

    figure: Figure
    ours: float
    ours_fine: float
    cause: str
    matched: float | None
    detail: str

    @property
    def rel_diff(self) -> float:
        return rel_diff(self.ours, self.figure.value)


def classify(fig: Figure, runs: Mapping, fine: Mapping, closed_form: Mapping) -> Row:
    """The cause of one figure (see the module docstring). ``runs``, ``fine`` and
    ``closed_form``: {(trajectory, controller): SimulationResult} at the default step, at
    a quarter of it, and with the closed-form plant."""
    key = (fig.trajectory, fig.controller)
    run = runs[key]
    ours, ours_fine, pub = value_of(fig, run), value_of(fig, fine[key]), fig.value
    if close(ours, pub):
        return Row(fig, ours, ours_fine, CAUSES[0], ours, "ours at the default step")
    for name, v in not_errors(fig, run).items():
        if close(v, pub):
            return Row(fig, ours, ours_fine, CAUSES[1], v, f"equals {name}, {v:.4g}")
    if key in closed_form:
        v = value_of(fig, closed_form[key])
        if close(v, pub):
            return Row(fig, ours, ours_fine, CAUSES[2], v,
                       f"the closed-form plant gives {v:.4g}")
    for name, v in signals(fig, run).items():
        if close(v, pub):
            return Row(fig, ours, ours_fine, CAUSES[3], v, f"equals {name}, {v:.4g}")
    sibling = (SIBLING[fig.trajectory], fig.controller)
    if sibling in runs:
        v = value_of(fig, runs[sibling])
        if close(v, pub):
            return Row(fig, ours, ours_fine, CAUSES[3], v,
                       f"equals the same figure on {sibling[0]}, {v:.4g}")
    if fig.kind != "torque" and abs(ours - pub) <= STUDY_ABS_TOL:
        return Row(fig, ours, ours_fine, CAUSES[4], None,
                   f"|published - ours| = {abs(ours - pub):.2g} {fig.unit}, below the "
                   f"study's AbsTol {STUDY_ABS_TOL:g}")
    return Row(fig, ours, ours_fine, CAUSES[5], None,
               "tried: the default step, the closed-form plant, "
               + ", ".join(signals(fig, run)) + f", {SIBLING[fig.trajectory]}"
               + (", the reference coordinate" if fig.kind == "task error" else ""))


def reproduction(runs: Mapping, fine: Mapping, closed_form: Mapping,
                 exchange_circles: bool = False) -> list[Row]:
    """Every published figure classified; ``exchange_circles``: read the circle tables
    with circle I and circle II exchanged (hypothesis 1)."""
    rows = []
    for fig in figures():
        if exchange_circles and fig.trajectory in CIRCLES_EXCHANGED:
            fig = Figure(fig.table, CIRCLES_EXCHANGED[fig.trajectory], fig.controller, fig.kind,
                         fig.quantity, fig.index, fig.value, fig.unit)
        rows.append(classify(fig, runs, fine, closed_form))
    return rows


def counts(rows: list[Row], by: str | None = None) -> dict:
    """The number of figures per cause, overall or per ``by`` ("table", "joint")."""
    out: dict = {}
    for r in rows:
        group = "all" if by is None else (r.figure.table if by == "table" else
                                          str(r.figure.index))
        out.setdefault(group, {c: 0 for c in CAUSES})[r.cause] += 1
    return out if by is not None else out["all"]


__all__ = ["CAUSES", "CIRCLES_EXCHANGED", "SIBLING", "STUDY_ABS_TOL", "TOLERANCE", "Row",
           "classify", "close", "counts", "not_errors", "rel_diff", "reproduction", "signals",
           "value_of"]
