"""Gain tuning: search scale factors of a controller's gains over a scenario.

Objective: the mean, over the scenario's runs, of the pose error as a length [m]: the
RMS tool position error sqrt(mean ||FK(q_ref) - FK(q)||^2) plus :data:`YAW_LENGTH_M`
times the RMS yaw error [rad], i.e. the RMS error of a point that far off the tool axis
(a gripper's finger) from the tool's rotation. Both parts are kept in each candidate.
Constraints (optional): the peak of |u| averaged over 5 ms bins (a peak that converges
with the step, unlike the raw one) stays at or below ``max_peak_torque`` [N m] on every
revolute joint and ``max_peak_force`` [N] on every prismatic one (a torque and a force
are never compared with one number); a run that violates one, diverges or fails makes
the candidate infeasible (objective = inf). The search is a log-spaced grid over the
chosen gains' scale factors (default) or Nelder-Mead on their logarithms; each point is
evaluated once, and a best point on the search bound is flagged (``on_bound``).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..control import PARAMETER_NAMES
from ..control.controller import THESIS_GAINS
from ..core.errors import ScaraPinError
from ..metrics.tracking import bin_means, task_rms, yaw_error
from ..model.robot import Robot, load_robot
from ..sim.batch import run_many
from ..sim.spec import RunSpec

#: The yaw error's weight in the objective: the distance from the tool axis of a point
#: whose error it becomes [m] (the objective is position RMS + YAW_LENGTH_M x yaw RMS).
YAW_LENGTH_M = 0.05


@dataclass(frozen=True)
class Candidate:
    scales: dict
    objective: float  #: mean of RMS position + YAW_LENGTH_M x RMS yaw [m] (inf: infeasible)
    peak_torque: float  #: largest peak |u| of a revolute joint over the runs [N m]
    note: str = ""
    position_rms: float = math.inf  #: mean RMS tool position error [m]
    yaw_rms: float = math.inf  #: mean RMS tool yaw error [rad]
    peak_force: float = math.nan  #: largest peak |u| of a prismatic joint [N] (NaN: none)


@dataclass(frozen=True)
class TuningResult:
    controller: str
    parameters: tuple[str, ...]
    max_peak_torque: float | None
    thesis: Candidate  #: the base gains (all scales 1), as evaluated
    best: Candidate
    evaluated: list[Candidate]
    base_gains: object = None  #: the Gains the scales multiply
    bounds: tuple[float, float] = (0.1, 10.0)
    max_peak_force: float | None = None  #: the prismatic joints' limit [N]

    @property
    def on_bound(self) -> list[str]:
        """The tuned gains whose best scale lies on the search bound (search wider)."""
        lo, hi = self.bounds
        return [k for k, v in self.best.scales.items()
                if math.isclose(v, lo, rel_tol=1e-9) or math.isclose(v, hi, rel_tol=1e-9)]

    @property
    def feasible(self) -> bool:
        return math.isfinite(self.best.objective)

    def best_gains(self):
        g = self.base_gains
        if g is None:
            g = THESIS_GAINS
        return g.scaled(self.best.scales, name=f"tuned from {g.name}")


def binned_peak(result, rate_hz: float = 200.0) -> np.ndarray:
    """Peak |u| per joint of u averaged over bins of 1/rate_hz s [N m, N]: converges with
    the step, where the raw peak of a stiff loop depends on it."""
    means, counts, _ = bin_means(result.t, result.u, rate_hz)
    return np.abs(means[counts > 0]).max(axis=0)


def peaks_by_kind(results) -> tuple[float, float]:
    """(largest binned peak |u| of a revolute joint [N m], of a prismatic joint [N]) over
    ``results``; NaN for a kind no robot has. Torques and forces are never compared."""
    peaks = [(binned_peak(r), r.info.joint_units) for r in results]
    out = []
    for unit in ("rad", "m"):
        vals = [float(p[j]) for p, units in peaks for j, u in enumerate(units) if u == unit]
        out.append(max(vals) if vals else math.nan)
    return out[0], out[1]


def evaluate(scales: dict, base: Sequence[RunSpec], *, max_peak_torque: float | None,
             workers: int | None, max_peak_force: float | None = None) -> Candidate:
    """Objective and constraints of one set of gain scale factors over ``base`` runs:
    ``max_peak_torque`` [N m] on the revolute joints, ``max_peak_force`` [N] on the
    prismatic ones (binned peaks, :func:`binned_peak`)."""
    specs = [dataclasses.replace(s, gain_scale=tuple(sorted(scales.items()))) for s in base]
    try:
        results = run_many(specs, workers=workers)
    except ScaraPinError as exc:  # a diverging candidate
        return Candidate(dict(scales), math.inf, math.inf, str(exc).split(";")[0])
    torque, force = peaks_by_kind(results)
    position = float(np.mean([task_rms(r) for r in results]))
    yaw = float(np.mean([yaw_error(r)["rms"] for r in results]))
    broken = []
    if max_peak_torque is not None and torque > max_peak_torque:
        broken.append(f"peak |u| {torque:.3g} N m > {max_peak_torque:g} N m")
    if max_peak_force is not None and force > max_peak_force:
        broken.append(f"peak force {force:.3g} N > {max_peak_force:g} N")
    objective = math.inf if broken else position + YAW_LENGTH_M * yaw
    return Candidate(dict(scales), objective, torque, "; ".join(broken), position, yaw, force)


def tune(controller: str, base: Sequence[RunSpec], *, parameters: Sequence[str] = ("kp", "kd"),
         bounds: tuple[float, float] = (0.1, 10.0), max_peak_torque: float | None = None,
         max_peak_force: float | None = None, method: str = "grid", points: int = 5,
         max_evals: int = 40, workers: int | None = None,
         progress: Callable[[str], None] | None = None) -> TuningResult:
    """Search scale factors of ``parameters`` (of the thesis gains) for ``controller``.

    base : the scenario, RunSpecs whose controller is replaced by ``controller``
    max_peak_torque [N m], max_peak_force [N] : the limits of the revolute and the
    prismatic joints' binned peak |u| (None: no limit)
    bounds : range of each scale factor; grid: ``points`` log-spaced values each
    """
    note = progress or (lambda m: None)
    for p in parameters:
        if p not in PARAMETER_NAMES:
            raise ScaraPinError(f"unknown gain {p!r}: expected one of "
                                f"{', '.join(PARAMETER_NAMES)}")
    lo, hi = bounds
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ScaraPinError(f"bounds must satisfy 0 < low < high, got {bounds}")
    if method not in ("grid", "nelder-mead"):
        raise ScaraPinError(f"unknown method {method!r}: expected grid or nelder-mead")
    base = [dataclasses.replace(s, controller=controller) for s in base]
    if not base:
        raise ScaraPinError("the scenario has no runs")
    for name, v in (("max_peak_torque [N m]", max_peak_torque),
                    ("max_peak_force [N]", max_peak_force)):
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ScaraPinError(f"{name} must be a finite number > 0, got {v!r}")
    if isinstance(points, bool) or not isinstance(points, int) or not 1 <= points <= 100:
        raise ScaraPinError(f"points must be an integer from 1 to 100, got {points!r}")
    if points ** len(parameters) > 10_000:
        raise ScaraPinError(f"a grid of {points} points on {len(parameters)} gains has "
                            f"{points ** len(parameters)} candidates (limit 10,000): use fewer "
                            "points or Nelder-Mead")
    evaluated: list[Candidate] = []
    seen: dict[tuple, Candidate] = {}

    def run(scales: dict) -> Candidate:
        key = tuple(sorted((k, round(v, 12)) for k, v in scales.items()))
        if key in seen:
            return seen[key]
        c = evaluate(scales, base, max_peak_torque=max_peak_torque,
                     max_peak_force=max_peak_force, workers=workers)
        seen[key] = c
        evaluated.append(c)
        note(f"  {len(evaluated):3d}: {', '.join(f'{k} x{v:.3g}' for k, v in scales.items())}"
             f" -> {c.objective:.4e} m, peak |u| {c.peak_torque:.3g} N m"
             + (f", {c.peak_force:.3g} N" if math.isfinite(c.peak_force) else "")
             + (f" ({c.note})" if c.note else ""))
        return c

    thesis = run({p: 1.0 for p in parameters})
    if method == "grid":
        values = np.geomspace(lo, hi, points)
        for combo in itertools.product(values, repeat=len(parameters)):
            run(dict(zip(parameters, map(float, combo), strict=True)))
    else:
        def f(x):
            scales = {p: float(np.clip(math.exp(v), lo, hi))
                      for p, v in zip(parameters, x, strict=True)}
            c = run(scales)
            return c.objective if math.isfinite(c.objective) else 1e3

        minimize(f, np.zeros(len(parameters)), method="Nelder-Mead",
                 options={"maxfev": max_evals, "xatol": 0.05, "fatol": 1e-9})
    best = min(evaluated, key=lambda c: c.objective)
    first = base[0]
    robot = first.robot if isinstance(first.robot, Robot) else load_robot(first.robot)
    return TuningResult(controller, tuple(parameters), max_peak_torque, thesis, best,
                        evaluated, first.gains_or_default(robot), (lo, hi), max_peak_force)
