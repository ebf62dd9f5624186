"""Many runs: a list of :class:`~scara_pin.sim.spec.RunSpec` on a process pool or a
Dask cluster (the result tables of the study's layout are
:mod:`scara_pin.metrics.tracking.tables`).

:func:`run_many` runs specs on all cores by default, or on Dask, and returns them in
the order given (one run per task: single compiled runs beat lockstep batches, see
``benchmarks/bench_simulation.py``). A failed run raises its error, or, with
``failures="record"``, comes back as a :class:`Failure` with its message: the one
outcome type of the report, ``tune``, sweeps and the design studies
(:func:`run_recorded`; all of them run on :class:`~scara_pin.core.executor.Executor`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..core.errors import ScaraPinError
from ..core.executor import Executor
from ..motion.trajectory import SingularPathWarning
from .result import SimulationResult
from .simulate import run
from .spec import RunSpec


@dataclass(frozen=True)
class Failure:
    """A run that failed.

    spec : its RunSpec (None when the spec itself could not be built)
    kind : the error's type name ("DivergenceError", "ScaraPinError", ...)
    message : the error's message
    """

    spec: RunSpec | None
    kind: str
    message: str

    @classmethod
    def of(cls, spec: RunSpec | None, exc: BaseException) -> Failure:
        """The failure of ``spec`` by ``exc``."""
        return cls(spec, type(exc).__name__, str(exc))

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


def run_recorded(spec: RunSpec) -> SimulationResult | Failure:
    """Run one spec quietly; a ScaraPinError (a divergence, a refused spec) comes back
    as its :class:`Failure` (module-level for workers)."""
    try:
        return run_spec(spec)
    except ScaraPinError as exc:
        return Failure.of(spec, exc)


def run_many(specs: RunSpec | Sequence[RunSpec], *, workers: int | None = None,
             dask: str | None = None, failures: str = "raise",
             progress: Callable[[float], None] | None = None) -> list:
    """Run one spec or many: the one way the report, tune and the library run 1..N
    simulations. Results come back in the order of ``specs`` (a list of one for a single
    spec).

    specs : a RunSpec, or a sequence of them
    workers : local processes (default: all cores; 1 runs in this process)
    dask : a Dask scheduler's address (``tcp://host:8786``) to run on instead
    failures : "raise" (the first failed run raises) or "record" (a :class:`Failure`)
    progress : callable(fraction done), or None
    """
    if failures not in ("raise", "record"):
        raise ScaraPinError(f"failures must be 'raise' or 'record', got {failures!r}")
    specs = [specs] if isinstance(specs, RunSpec) else list(specs)
    out: list = [None] * len(specs)
    with Executor(workers, dask) as executor:
        for done, (i, r) in enumerate(executor.imap(run_recorded, specs), start=1):
            if isinstance(r, Failure) and failures == "raise":
                raise ScaraPinError(f"{r.spec.label()}: {r.message}")
            out[i] = r
            if progress:
                progress(done / len(specs))
    return out
