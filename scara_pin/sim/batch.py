"""Many runs: a list of :class:`~scara_pin.sim.spec.RunSpec` on a process pool (the
result tables of the study's layout are :mod:`scara_pin.metrics.tracking.tables`).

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

from ..core.errors import ScaraPinError
from ..core.processes import worker_pool
from ..motion.trajectory import SingularPathWarning
from .result import SimulationResult
from .simulate import run
from .spec import RunSpec


@dataclass(frozen=True)
class Failure:
    """A run that failed: its spec, the error's type name and message."""

    spec: RunSpec
    kind: str
    message: str

    @property
    def status(self) -> str:
        """As a sweep's record names it: "diverged" (the integration ran away) or
        "failed" (any other error)."""
        return "diverged" if self.kind == "DivergenceError" else "failed"

    @property
    def error(self) -> str:
        """As a sweep's record words it: the message of a divergence, else the error's
        type and message."""
        return self.message if self.status == "diverged" else f"{self.kind}: {self.message}"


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
