"""Gain tuning: search scale factors of a controller's gains over a scenario.

Objective: the mean, over the scenario's runs, of the RMS task-space position
error sqrt(mean ||FK(qd) - FK(q)||^2) [m] (one unit for every axis).
Constraint (optional): the peak |u| of every joint stays at or below
``max_peak_torque`` [N m, N]; a run that violates it, diverges or fails makes the
candidate infeasible (objective = inf). The search is a log-spaced grid over the
chosen gains' scale factors (default) or Nelder-Mead on their logarithms.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .experiments import run_many
from .params import ScaraPinError
from .sim.spec import RunSpec

GAINS = ("kp", "kd", "ks", "lam", "phi", "sigma")


@dataclass(frozen=True)
class Candidate:
    scales: dict
    objective: float  #: mean RMS task error [m] (inf if infeasible)
    peak_torque: float  #: largest peak |u| over the runs [N m, N]
    note: str = ""


@dataclass(frozen=True)
class TuningResult:
    controller: str
    parameters: tuple[str, ...]
    max_peak_torque: float | None
    thesis: Candidate
    best: Candidate
    evaluated: list[Candidate]

    def best_gains(self):
        from .controllers import THESIS_GAINS

        g = THESIS_GAINS
        scaled = {k: getattr(g, k) * f for k, f in self.best.scales.items()}
        return g.replace(name="tuned", **scaled)


def _task_rms(result) -> float:
    p, p_ref = result.task_positions("urdf")
    return float(np.sqrt(((p_ref - p) ** 2).sum(axis=1).mean()))


def evaluate(scales: dict, base: Sequence[RunSpec], *, max_peak_torque: float | None,
             workers: int | None) -> Candidate:
    """Objective and constraint of one set of gain scale factors over ``base`` runs."""
    specs = [dataclasses.replace(s, gain_scale=tuple(sorted(scales.items()))) for s in base]
    try:
        results = run_many(specs, workers=workers)
    except ScaraPinError as exc:  # a diverging candidate
        return Candidate(dict(scales), math.inf, math.inf, str(exc).split(";")[0])
    peak = max(float(np.abs(r.u).max()) for r in results)
    obj = float(np.mean([_task_rms(r) for r in results]))
    if max_peak_torque is not None and peak > max_peak_torque:
        return Candidate(dict(scales), math.inf, peak, f"peak |u| {peak:.3g} > limit")
    return Candidate(dict(scales), obj, peak)


def tune(controller: str, base: Sequence[RunSpec], *, parameters: Sequence[str] = ("kp", "kd"),
         bounds: tuple[float, float] = (0.1, 10.0), max_peak_torque: float | None = None,
         method: str = "grid", points: int = 5, max_evals: int = 40,
         workers: int | None = None,
         progress: Callable[[str], None] | None = None) -> TuningResult:
    """Search scale factors of ``parameters`` (of the thesis gains) for ``controller``.

    base : the scenario, RunSpecs whose controller is replaced by ``controller``
    bounds : range of each scale factor; grid: ``points`` log-spaced values each
    """
    note = progress or (lambda m: None)
    for p in parameters:
        if p not in GAINS:
            raise ScaraPinError(f"unknown gain {p!r}: expected one of {', '.join(GAINS)}")
    lo, hi = bounds
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ScaraPinError(f"bounds must satisfy 0 < low < high, got {bounds}")
    if method not in ("grid", "nelder-mead"):
        raise ScaraPinError(f"unknown method {method!r}: expected grid or nelder-mead")
    base = [dataclasses.replace(s, controller=controller) for s in base]
    if not base:
        raise ScaraPinError("the scenario has no runs")
    evaluated: list[Candidate] = []

    def run(scales: dict) -> Candidate:
        c = evaluate(scales, base, max_peak_torque=max_peak_torque, workers=workers)
        evaluated.append(c)
        note(f"  {len(evaluated):3d}: {', '.join(f'{k} x{v:.3g}' for k, v in scales.items())}"
             f" -> {c.objective:.4e} m, peak |u| {c.peak_torque:.3g} {c.note}")
        return c

    thesis = run({p: 1.0 for p in parameters})
    if method == "grid":
        values = np.geomspace(lo, hi, points)
        for combo in itertools.product(values, repeat=len(parameters)):
            run(dict(zip(parameters, map(float, combo), strict=True)))
    else:
        from scipy.optimize import minimize

        def f(x):
            scales = {p: float(np.clip(math.exp(v), lo, hi))
                      for p, v in zip(parameters, x, strict=True)}
            c = run(scales)
            return c.objective if math.isfinite(c.objective) else 1e3

        minimize(f, np.zeros(len(parameters)), method="Nelder-Mead",
                 options={"maxfev": max_evals, "xatol": 0.05, "fatol": 1e-9})
    best = min(evaluated, key=lambda c: c.objective)
    return TuningResult(controller, tuple(parameters), max_peak_torque, thesis, best, evaluated)
