"""Many runs: a list of :class:`~scara_pin.sim.spec.RunSpec` on a process pool, and
the result tables of the study's layout.

:func:`run_many` runs specs in a deterministic order, on all cores by default (one
run per task: single compiled runs beat lockstep batches, see
``benchmarks/bench_simulation.py``). A failed run raises its error, or, with
``failures="record"``, comes back as a :class:`Failure` with its message.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from .metrics import chattering, contour_error, joint_error, task_error, task_rms, torque
from .params import ScaraPinError
from .processes import worker_pool
from .sim.result import SimulationResult
from .sim.simulate import run
from .sim.spec import RunSpec
from .trajectory import SingularPathWarning


@dataclass(frozen=True)
class Failure:
    """A run that failed: its spec, the error's type name and message."""

    spec: RunSpec
    kind: str
    message: str


def run_spec(spec: RunSpec) -> SimulationResult:
    """Run one spec quietly (no singular-path warnings; module-level for workers)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SingularPathWarning)
        return run(spec, warn=False)


def _run_recorded(spec: RunSpec) -> SimulationResult | Failure:
    try:
        return run_spec(spec)
    except ScaraPinError as exc:
        return Failure(spec, type(exc).__name__, str(exc))


def run_many(specs: RunSpec | Sequence[RunSpec], *, workers: int | None = None,
             failures: str = "raise",
             progress: Callable[[float], None] | None = None) -> list:
    """Run one spec or many, on a process pool (``workers`` processes, default: all
    cores; 1 runs in this process): the one way the report, tune and the library run
    1..N simulations. Results come back in the order of ``specs`` (a list of one for a
    single spec).

    failures : "raise" (the first failed run raises its ScaraPinError) or "record"
        (a failed run is a :class:`Failure` in the list)
    """
    if failures not in ("raise", "record"):
        raise ScaraPinError(f"failures must be 'raise' or 'record', got {failures!r}")
    specs = [specs] if isinstance(specs, RunSpec) else list(specs)
    workers = (os.cpu_count() or 1) if workers is None else workers
    out: list = [None] * len(specs)
    done = 0

    def store(i, r):
        nonlocal done
        if isinstance(r, Failure) and failures == "raise":
            raise ScaraPinError(f"{r.spec.label()}: {r.message}")
        out[i] = r
        done += 1
        if progress:
            progress(done / len(specs))

    if workers <= 1 or len(specs) <= 1:
        for i, spec in enumerate(specs):
            store(i, _run_recorded(spec))
        return out
    with worker_pool(min(workers, len(specs))) as pool:
        futures = [pool.submit(_run_recorded, s) for s in specs]
        for i, f in enumerate(futures):
            store(i, f.result())
    return out


# ------------------------------------------------------------------ tables of results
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
