"""Sweeps: resumable runs of a scenario on a local process pool or a Dask cluster.

:func:`run_sweep` writes each finished run at once as a line of ``runs.jsonl``
(inputs, metrics with units, or the error), so an interrupted sweep resumes where it
stopped and never recomputes or loses a finished run. A failed run is recorded with
its error and the rest go on. The folder is marked and locked while the sweep runs.
At the end :mod:`scara_pin.sweeps.summary` writes ``results.csv``,
``results.json``, ``summary.md`` and figures. The scenario format is
:mod:`scara_pin.sweeps.scenario`.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..core.errors import ScaraPinError
from ..core.executor import Executor
from ..core.io import FolderLock, check_folder_target, mark_folder, os_errors, write_text
from ..metrics.tracking import flat_metrics
from ..sim.batch import Failure, run_recorded
from ..sim.result import SimulationResult
from ..sim.spec import RunSpec
from .scenario import (  # noqa: F401 - the scenario API, also reachable from here
    PARAMETERS,
    REQUIRED,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
    run_id,
)
from .summary import (  # noqa: F401 - read_results: the sweep's API
    RESULT_FILES,
    SweepResults,
    read_results,
    write_results,
)

#: Every file a sweep writes into its folder (its manifest; they change as it resumes).
SWEEP_FILES = ("scenario.json", "runs.jsonl", *RESULT_FILES)


def spec_of(params: dict) -> RunSpec:
    """The RunSpec of one sweep point (flat parameters, dotted scale keys)."""
    return RunSpec.from_params(params)


def _record(params: dict, result: SimulationResult | Failure, wall: float) -> dict:
    """The runs.jsonl record of one run: its inputs, status, metrics and error."""
    record: dict[str, Any] = {"id": run_id(params), "inputs": params}
    if isinstance(result, Failure):
        record.update(status=result.status, metrics={}, error=result.error)
    else:
        values, units = flat_metrics(result)
        bad = [k for k, v in values.items() if isinstance(v, float) and not math.isfinite(v)]
        if bad:  # JSON holds no NaN: such a run is a failure, named
            record.update(status="failed", metrics={}, error=f"non-finite metric {bad[0]} = "
                          f"{values[bad[0]]} (and {len(bad) - 1} more)")
        else:
            record.update(status="ok", metrics=values, error="",
                          units={**units, "wall_time_s": "s"})
    record["wall_time_s"] = wall
    return record


#: The statuses of a runs.jsonl record.
STATUSES = ("ok", "diverged", "failed")


def record_problem(rec) -> str | None:
    """What is wrong with a runs.jsonl record's shape, or None if it is whole: an id,
    inputs, a known status, metrics (non-empty when ok, with their units) and an error."""
    if not isinstance(rec, dict):
        return "not an object"
    for key, kind in (("id", str), ("inputs", dict), ("status", str), ("metrics", dict),
                      ("error", str)):
        if not isinstance(rec.get(key), kind):
            return f"no {key} ({kind.__name__})"
    if rec["status"] not in STATUSES:
        return f"unknown status {rec['status']!r}"
    if rec["id"] != run_id(rec["inputs"]):
        return "its id does not match its inputs"
    if rec["status"] == "ok":
        if not rec["metrics"] or not isinstance(rec.get("units"), dict):
            return "a finished run without metrics or units"
        if not all(isinstance(v, (int, float, str)) or v is None
                   for v in rec["metrics"].values()):
            return "a metric that is not a number"
        if any(re.match(r"[eu]\d+_", k) for k in rec["metrics"]):
            return "metrics named by joint number (an older scara-pin), not by joint role"
    return None


def sweep_task(params: dict) -> dict:
    """Run one sweep point; never raises: a failure comes back as a record with its
    error (a spec that cannot be built, a divergence, any other error)."""
    t0 = time.perf_counter()
    spec = None
    try:
        spec = spec_of(params)
        result = run_recorded(spec)
    except Exception as exc:  # noqa: BLE001 - recorded, and the sweep goes on
        result = Failure.of(spec, exc)
    return _record(params, result, time.perf_counter() - t0)


def read_records(path: Path, *, note: Callable[[str], None] | None = None
                 ) -> dict[str, dict]:
    """Finished records of a runs.jsonl by id.

    A damaged line (a kill mid-write, binary garbage, a bad line in the middle, a
    record of the wrong shape: :func:`record_problem`) is skipped with a warning naming
    its line number, and the file is rewritten without it; those runs are run again.
    """
    if not path.is_file():
        return {}
    with os_errors(path, "read"):
        text = path.read_bytes().decode("utf-8", errors="replace")
    records, good, bad = {}, [], []
    for number, line in enumerate(text.splitlines(), start=1):
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, RecursionError):
            rec = None
        if rec is None or record_problem(rec) is not None:
            bad.append(number)
            continue
        records[rec["id"]] = rec
        good.append(line)
    if bad:
        shown = ", ".join(map(str, bad[:10])) + (" ..." if len(bad) > 10 else "")
        message = (f"{path}: skipped {len(bad)} damaged line(s) (line {shown}); "
                   "their runs will be run again")
        warnings.warn(message, stacklevel=2)
        if note:
            note(f"warning: {message}")
        with os_errors(path):
            write_text(path, "".join(g + "\n" for g in good))
    return records


def run_sweep(scenario: Scenario, out: str | Path, *, workers: int | None = None,
              dask: str | None = None, progress: Callable[[str], None] | None = None,
              figures: bool = True) -> SweepResults:
    """Run (or resume) a sweep into ``out``; returns its results (``.plot()``,
    ``.records()``, ``.csv_path``), as :func:`read_results` loads them later.

    Each run is one task (on the local pool or Dask); its record is written to
    ``runs.jsonl`` as it completes. The folder is locked while the sweep runs.

    scenario : a Scenario (:func:`load_scenario`, :func:`parse_scenario`)
    out : the output folder (a folder of the same scenario resumes)
    workers : local processes (default all cores); dask : a scheduler's address instead
    progress : callable(message), a line per run, or None
    figures : draw the sweep's figures at the end
    """
    note = progress or (lambda m: None)
    runs = scenario.runs()
    fingerprint = scenario.fingerprint()
    out = check_folder_target(out, kind="sweep", force=False, resume=True)
    meta = out / "scenario.json"
    if out.is_dir() and any(out.iterdir()):
        found = _fingerprint_of(meta)
        if found is None:
            raise ScaraPinError(f"{out} is a sweep folder whose scenario.json is missing or "
                                "damaged, so what it holds cannot be matched to this "
                                "scenario; choose another --out")
        if found != fingerprint:
            raise ScaraPinError(f"{out} holds the sweep of another scenario; choose another "
                                "--out (a folder of this scenario resumes)")
    # contacts the scheduler before any folder exists
    with Executor(workers, dask, resume="the finished runs are kept, run the sweep again "
                  "to resume") as executor:
        return _run_into(scenario, out, executor, runs, fingerprint, note, figures)


def _run_into(scenario: Scenario, out: Path, executor: Executor, runs: list[dict],
              fingerprint: str, note: Callable[[str], None], figures: bool) -> SweepResults:
    """The sweep in a checked folder ``out``: the runs not yet recorded, then the results."""
    meta = out / "scenario.json"
    created = not out.exists()
    with os_errors(out):
        out.mkdir(exist_ok=True)
    finished = 0  # records written by this call
    try:
        with FolderLock(out):
            mark_folder(out, "sweep", files=dict.fromkeys(SWEEP_FILES))
            with os_errors(meta):
                write_text(meta, json.dumps({"name": scenario.name, "fingerprint": fingerprint,
                                             "source": scenario.source, "runs": len(runs)},
                                            indent=1))
            jsonl = out / "runs.jsonl"
            done = read_records(jsonl, note=note)
            todo, seen = [], set(done)
            for params in runs:
                rid = run_id(params)
                if rid not in seen:
                    todo.append(params)
                    seen.add(rid)
            note(f"sweep '{scenario.name}': {len(runs)} runs, {len(runs) - len(todo)} already "
                 f"done, {len(todo)} to run")
            t0 = time.perf_counter()
            with os_errors(jsonl), open(jsonl, "a") as fh, \
                    contextlib.closing(executor.imap(sweep_task, todo)) as results:
                for _, rec in results:
                    fh.write(json.dumps(rec, allow_nan=False) + "\n")
                    fh.flush()
                    os.fsync(fh.fileno())
                    finished += 1
                    done[rec["id"]] = rec
                    note(f"  [{finished}/{len(todo)}] {rec['status']:8s} "
                         f"{_short(rec['inputs'])} ({time.perf_counter() - t0:.1f} s)")
            return write_results(scenario, out, done, figures=figures)
    except BaseException:
        if created and not finished:  # a new folder that holds no run: leave nothing
            shutil.rmtree(out, ignore_errors=True)
        raise


def _fingerprint_of(meta: Path) -> str | None:
    """The fingerprint recorded in a sweep folder's scenario.json (None if unreadable)."""
    try:
        data = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data.get("fingerprint") if isinstance(data, dict) else None


def _short(params: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in params.items() if k not in ("conventions",))


