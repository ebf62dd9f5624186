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

import asyncio
import contextlib
import json
import logging
import math
import os
import re
import shutil
import socket
import sys
import threading
import time
import warnings
from collections.abc import Callable
from concurrent.futures import as_completed as done
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from ..core.errors import ScaraPinError
from ..core.io import FolderLock, check_folder_target, mark_folder, os_errors, write_text
from ..core.processes import worker_pool
from ..engine.integrators import DivergenceError
from ..metrics.tracking import flat_metrics
from ..sim.batch import run_spec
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


def _record(params: dict, result, wall: float) -> dict:
    """The runs.jsonl record of one run: its inputs, status, metrics and error."""
    record: dict[str, Any] = {"id": run_id(params), "inputs": params}
    if isinstance(result, DivergenceError):
        record.update(status="diverged", metrics={}, error=str(result))
    elif isinstance(result, Exception):
        record.update(status="failed", metrics={}, error=f"{type(result).__name__}: {result}")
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
    try:
        result = run_spec(spec_of(params))
    except Exception as exc:  # noqa: BLE001 - recorded, and the sweep goes on
        result = exc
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


#: How long to wait for a Dask scheduler to answer, and for its first worker [s].
DASK_CONNECT_S = 10.0
DASK_WORKERS_S = 60.0
#: How long a sweep waits for a scheduler that stopped answering mid-sweep [s].
DASK_LOST_S = 10.0


def _watch_scheduler(client, stop: threading.Event, lost: threading.Event) -> None:
    """Close ``client`` (waking the sweep's wait) once its scheduler has not answered for
    :data:`DASK_LOST_S`, instead of distributed's own, minute-long reconnection."""
    since = None
    while not stop.wait(0.25):
        if client.status == "running":
            since = None
            continue
        since = time.monotonic() if since is None else since
        if time.monotonic() - since > DASK_LOST_S:
            lost.set()
            with contextlib.suppress(Exception):
                client.close(timeout=1)
            return


def _tcp_host_port(address: str) -> tuple[str | None, int | None]:
    """The host and port of a ``tcp://host:port`` address (or ``host:port``), else None."""
    parsed = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        port = parsed.port
    except ValueError:
        return None, None
    if parsed.scheme != "tcp" or not parsed.hostname or port is None:
        return None, None
    return parsed.hostname, port


def _probe(address: str, timeout: float) -> None:
    """Check that ``address`` speaks Dask's protocol (its comm handshake) within
    ``timeout`` seconds; raises on anything else. No Client is made, so a failed probe
    leaves no half-made client whose clean-up could hang the process later."""
    from distributed.comm import connect  # distributed: the optional [dask] extra

    async def handshake() -> None:
        comm = await asyncio.wait_for(connect(address, timeout=f"{timeout:g}s"), timeout)
        await comm.close()

    host, port = _tcp_host_port(address)
    if host is not None:  # a refused port answers at once; Dask's connect retries it
        with socket.create_connection((host, port), timeout=timeout):
            pass

    try:
        asyncio.get_running_loop()
    except RuntimeError:  # no loop running here (the CLI, a script): probe
        asyncio.run(handshake())


def _connect(Client, address: str):
    """A Dask client, after a protocol probe with a hard timeout (an address that answers
    with something else, an HTTP server say, would otherwise hang), and a wait for at
    least one worker."""
    try:
        _probe(address, DASK_CONNECT_S)
    except ConnectionRefusedError:
        raise ScaraPinError(f"cannot reach the Dask scheduler at {address!r}: the connection "
                            "was refused (nothing listens on that port); start one with "
                            "`dask scheduler`, or give its address, tcp://host:8786") from None
    except (TimeoutError, OSError):
        raise ScaraPinError(f"cannot reach the Dask scheduler at {address!r}: no Dask "
                            f"handshake within {DASK_CONNECT_S:g} s (nothing listens there, or "
                            "it is not a scheduler, a web server say); give the scheduler's "
                            "address, tcp://host:8786") from None
    except Exception as exc:  # noqa: BLE001 - a bad address, a protocol error
        raise ScaraPinError(f"cannot reach the Dask scheduler at {address!r}: "
                            f"{type(exc).__name__}: {exc}") from None
    try:
        client = Client(address, timeout=f"{DASK_CONNECT_S:g}s")
    except Exception as exc:  # noqa: BLE001 - any connection failure
        raise ScaraPinError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from None
    if not client.scheduler_info().get("workers"):
        print(f"sweep: waiting up to {DASK_WORKERS_S:g} s for a worker of {address}",
              file=sys.stderr, flush=True)
        try:
            client.wait_for_workers(1, timeout=DASK_WORKERS_S)
        except Exception:  # noqa: BLE001 - TimeoutError in several flavours
            with contextlib.suppress(Exception):
                client.close(timeout=5)
            raise ScaraPinError(f"the Dask scheduler at {address!r} has no workers (waited "
                                f"{DASK_WORKERS_S:g} s); start some with `dask worker "
                                f"{address}`") from None
    return client


def point_executor(workers: int | None, dask: str | None,
                   task: Callable[[dict], dict] | None = None):
    """A function mapping sweep points to an iterator of records (as they complete), on
    a local process pool or a Dask cluster; each point is ``task(point)`` (default
    :func:`sweep_task`: one run; a picklable module-level function that never raises)."""
    task = sweep_task if task is None else task
    if dask is not None:
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise ScaraPinError("--dask needs the 'distributed' package: pip install "
                                "'scara-pin[dask]'") from None
        client = _connect(Client, dask)

        def run(tasks):
            futures = client.map(task, tasks, pure=False)
            # a lost scheduler: our one line, not distributed's ERROR lines
            quiet = [logging.getLogger(name) for name in
                     {"distributed", *logging.root.manager.loggerDict}
                     if name.split(".", 1)[0] == "distributed"]
            levels = [q.level for q in quiet]
            for q in quiet:
                q.setLevel(logging.CRITICAL + 1)
            stop, lost = threading.Event(), threading.Event()
            threading.Thread(target=_watch_scheduler, args=(client, stop, lost),
                             name="dask-watch", daemon=True).start()
            try:
                for fut in as_completed(futures):
                    try:
                        yield fut.result()
                    except Exception as exc:  # noqa: BLE001 - the cluster, not a run
                        why = (f"its scheduler stopped answering for {DASK_LOST_S:g} s"
                               if lost.is_set() else
                               f"{type(exc).__name__}: {' '.join(str(exc).split())}")
                        raise ScaraPinError(
                            f"the Dask cluster at {dask!r} failed mid-sweep ({why}); the "
                            "finished runs are kept, "
                            "run the sweep again to resume") from None
            finally:
                stop.set()
                with contextlib.suppress(Exception):
                    client.close(timeout=5)
                for q, level in zip(quiet, levels, strict=True):
                    q.setLevel(level)
        return run
    n = (os.cpu_count() or 1) if workers is None else workers

    def run(tasks):
        if n <= 1:
            for params in tasks:
                yield task(params)
            return
        with worker_pool(n) as pool:
            for fut in done([pool.submit(task, p) for p in tasks]):
                yield fut.result()
    return run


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
    executor = point_executor(workers, dask)  # contacts the scheduler before any folder exists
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
                    contextlib.closing(executor(todo)) as results:
                for rec in results:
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


