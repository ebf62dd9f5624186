"""Parameter sweeps: declarative scenarios (TOML), resumable runs, pools and Dask.

A scenario file::

    name = "payload"
    [base]                        # every run starts from these values
    robot = "rprr"
    trajectory = "linear-1"
    conventions = "published"
    [grid]                        # full factorial over these lists
    controller = ["pd", "pd-smc", "apd-smc"]
    payload = [0.0, 1.0, 2.0]
    [monte_carlo]                 # optional: n seeded draws for every grid point
    n = 20
    seed = 1
    uniform = { friction_scale = [0.5, 2.0] }
    normal = { "mass_scale.forearm" = [1.0, 0.1] }   # mean, SD
    choice = { trajectory = ["linear-1", "circle-2"] }

Parameters: see :data:`PARAMETERS`. ``scale`` parameters use dotted names
(``mass_scale.tool``, ``inertia_scale.arm``, ``gain_scale.kd``).

:func:`run_sweep` writes each finished run at once as a line of ``runs.jsonl``
(inputs, metrics or error), so an interrupted sweep resumes where it stopped and
never recomputes or loses a finished run. A failed run is recorded with its error
and the rest go on. At the end it writes ``results.csv`` and ``results.json`` (one
row per run, in scenario order), ``summary.md`` and summary figures.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import itertools
import json
import math
import os
import re
import time
import tomllib
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .io import (
    FolderLock,
    check_folder_target,
    mark_folder,
    os_errors,
    write_file,
    write_text,
)
from .params import ScaraPinError
from .sim.spec import SWEEP_PARAMETERS, RunSpec


class ScenarioError(ScaraPinError):
    """A malformed scenario: the message names the file, the section and the field."""


#: Parameter name -> check(value) (raises ScaraPinError naming the field); derived from
#: the fields of :class:`~scara_pin.sim.spec.RunSpec`, with dotted scale keys.
PARAMETERS = SWEEP_PARAMETERS
REQUIRED = ("robot", "trajectory", "controller")
#: Fewest runs per group for which the summary figure draws a box plot (else points).
MIN_BOX_RUNS = 8


@dataclass(frozen=True)
class MonteCarlo:
    n: int
    seed: int
    uniform: dict = field(default_factory=dict)
    normal: dict = field(default_factory=dict)
    choice: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Scenario:
    name: str
    base: dict
    grid: dict
    monte_carlo: MonteCarlo | None
    source: str = ""

    def runs(self) -> list[dict]:
        """Every run's parameters, in a fixed order (grid points x draws)."""
        keys = list(self.grid)
        points = [dict(zip(keys, combo, strict=True))
                  for combo in itertools.product(*(self.grid[k] for k in keys))] or [{}]
        draws: list[dict] = [{}]
        mc = self.monte_carlo
        if mc is not None:
            rng = np.random.default_rng(mc.seed)
            draws = []
            for _ in range(mc.n):
                d = {}
                for k, (lo, hi) in mc.uniform.items():
                    d[k] = float(rng.uniform(lo, hi))
                for k, (mu, sd) in mc.normal.items():
                    d[k] = float(rng.normal(mu, sd))
                for k, options in mc.choice.items():
                    d[k] = options[int(rng.integers(len(options)))]
                draws.append(d)
        out = []
        for point in points:
            for draw in draws:
                run = {**self.base, **point, **draw}
                for k, v in run.items():
                    try:
                        run[k] = PARAMETERS[k](v)
                    except ValueError as exc:  # ScaraPinError is a ValueError
                        raise ScenarioError(f"{self.source}: parameter '{k}' drawn or set to "
                                            f"{v!r}: {exc}") from None
                out.append(run)
        return out

    def fingerprint(self) -> str:
        return hashlib.sha1(json.dumps(self.runs(), sort_keys=True).encode()).hexdigest()[:16]


def _check_params(table: dict, where: str, *, lists: bool) -> dict:
    out = {}
    for key, value in _flatten(table).items():
        if key not in PARAMETERS:
            raise ScenarioError(f"{where}: unknown parameter '{key}' (known: "
                                f"{', '.join(sorted(PARAMETERS))})")
        values = value if lists else [value]
        if lists and (not isinstance(value, list) or not value):
            raise ScenarioError(f"{where}: parameter '{key}' must be a non-empty list")
        for v in values:
            try:
                PARAMETERS[key](v)
            except ValueError as exc:
                raise ScenarioError(f"{where}: parameter '{key}': {exc}") from None
        out[key] = value
    return out


def _flatten(table: dict, prefix: str = "") -> dict:
    """{'mass_scale': {'tool': [..]}} -> {'mass_scale.tool': [..]}."""
    out = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and name in ("mass_scale", "inertia_scale", "gain_scale"):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


_PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; errors name the field."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"no scenario file {str(path)!r}")
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") \
            from None
    except OSError as exc:
        raise ScenarioError(f"cannot read {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return parse_scenario(data, source=str(path))


def parse_scenario(data: dict, *, source: str = "scenario") -> Scenario:
    known = {"name", "base", "grid", "monte_carlo"}
    for key in data:
        if key not in known:
            raise ScenarioError(f"{source}: unknown section or key '{key}' (expected "
                                f"{', '.join(sorted(known))})")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not _PLAIN_NAME.fullmatch(name) or name in (".", ".."):
        raise ScenarioError(f"{source}: 'name' must be a plain name (letters, digits, '.', "
                            f"'_', '-'; no '/' or '..'), got {name!r}: it names the default "
                            "output folder sweeps/<name>")
    base = _check_params(data.get("base", {}), f"{source} [base]", lists=False)
    grid = _check_params(data.get("grid", {}), f"{source} [grid]", lists=True)
    mc = None
    if "monte_carlo" in data:
        m = data["monte_carlo"]
        where = f"{source} [monte_carlo]"
        for key in m:
            if key not in ("n", "seed", "uniform", "normal", "choice"):
                raise ScenarioError(f"{where}: unknown key '{key}' (expected n, seed, uniform, "
                                    "normal, choice)")
        n, seed = m.get("n"), m.get("seed", 0)
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise ScenarioError(f"{where}: 'n' must be an integer >= 1, got {n!r}")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise ScenarioError(f"{where}: 'seed' must be an integer >= 0, got {seed!r}")
        dists = {}
        for kind in ("uniform", "normal", "choice"):
            if kind == "choice":  # lists of values, like a grid
                dists[kind] = _check_params(m.get(kind, {}), f"{where}.choice", lists=True)
                continue
            table = _flatten(m.get(kind, {}))
            for key, v in table.items():
                if key not in PARAMETERS:
                    raise ScenarioError(f"{where}.{kind}: unknown parameter '{key}'")
                what = "[low, high]" if kind == "uniform" else "[mean, sd]"
                if not (isinstance(v, list) and len(v) == 2
                        and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                and math.isfinite(x) for x in v)):
                    raise ScenarioError(f"{where}.{kind}: '{key}' must be {what} of finite "
                                        f"numbers, got {v!r}")
                if kind == "uniform" and v[0] > v[1]:
                    raise ScenarioError(f"{where}.uniform: '{key}' needs low <= high, "
                                        f"got {v!r}")
                if kind == "normal" and v[1] < 0:
                    raise ScenarioError(f"{where}.normal: '{key}' needs an SD >= 0, "
                                        f"got {v[1]!r}")
            dists[kind] = table
        mc = MonteCarlo(n, seed, **dists)
    if not grid and mc is None and not base:
        raise ScenarioError(f"{source}: needs a [grid], a [monte_carlo] or at least a [base]")
    scenario = Scenario(name, base, grid, mc, source)
    runs = scenario.runs()
    for run in runs:
        missing = [k for k in REQUIRED if k not in run]
        if missing:
            raise ScenarioError(f"{source}: every run needs {', '.join(REQUIRED)}; "
                                f"'{missing[0]}' is set in neither [base] nor [grid]")
    return scenario


# ------------------------------------------------------------------ running
def run_id(params: dict) -> str:
    """A stable identifier of one run's parameters."""
    return hashlib.sha1(json.dumps(params, sort_keys=True).encode()).hexdigest()[:12]


def spec_of(params: dict) -> RunSpec:
    """The RunSpec of one sweep point (flat parameters, dotted scale keys)."""
    return RunSpec.from_params(params)


METRIC_COLUMNS: list[str] = (
    [f"e{j}_{s}" for s in ("mean", "sd", "rms") for j in range(1, 5)]
    + [f"task_{a}_{s}" for s in ("mean", "sd") for a in "xyz"]
    + [f"u{j}_max" for j in range(1, 5)] + [f"u{j}_peak" for j in range(1, 5)]
    + ["contour_mean", "contour_max"] + [f"u{j}_chattering" for j in range(1, 5)]
)


def metric_units(result) -> dict[str, str]:
    """The unit of each metric of one run (joint metrics in that joint's unit)."""
    units = {}
    for j, u in enumerate(result.info.joint_units, start=1):
        force = "N" if u == "m" else "N m"
        units.update({f"e{j}_mean": u, f"e{j}_sd": u, f"e{j}_rms": u, f"u{j}_max": force,
                      f"u{j}_peak": force, f"u{j}_chattering": f"{force}/s"})
    for a in "xyz":
        units.update({f"task_{a}_mean": "m", f"task_{a}_sd": "m"})
    units.update({"contour_mean": "m", "contour_max": "m", "wall_time_s": "s"})
    return units


def _record(params: dict, result, wall: float) -> dict:
    """The runs.jsonl record of one run: its inputs, status, metrics and error."""
    from .metrics import chattering, contour_error, joint_error, task_error, torque
    from .sim.integrators import DivergenceError

    record: dict[str, Any] = {"id": run_id(params), "inputs": params}
    if isinstance(result, DivergenceError):
        record.update(status="diverged", metrics={}, error=str(result))
    elif isinstance(result, Exception):
        record.update(status="failed", metrics={}, error=f"{type(result).__name__}: {result}")
    else:
        je, te, tq = joint_error(result), task_error(result), torque(result)
        c = contour_error(result)
        n = result.n_joints
        m = {}
        for s in ("mean", "sd", "rms"):
            for j in range(n):
                m[f"e{j + 1}_{s}"] = float(je[s][j])
        for s in ("mean", "sd"):
            for k, a in enumerate("xyz"):
                m[f"task_{a}_{s}"] = float(te[s][k])
        for j in range(n):
            m[f"u{j + 1}_max"] = float(tq["max"][j])
            m[f"u{j + 1}_peak"] = float(tq["peak_abs"][j])
        m["contour_mean"], m["contour_max"] = c["mean"], c["max"]
        for j, v in enumerate(chattering(result), start=1):  # per joint: never summed
            m[f"u{j}_chattering"] = float(v)
        record.update(status="ok", metrics=m, error="", units=metric_units(result))
    record["wall_time_s"] = wall
    return record


def sweep_task(params: dict) -> dict:
    """Run one sweep point; never raises: a failure comes back as a record with its
    error (a spec that cannot be built, a divergence, any other error)."""
    from .experiments import run_spec

    t0 = time.perf_counter()
    try:
        result = run_spec(spec_of(params))
    except Exception as exc:  # noqa: BLE001 - recorded, and the sweep goes on
        result = exc
    return _record(params, result, time.perf_counter() - t0)


def read_records(path: Path, *, note: Callable[[str], None] | None = None
                 ) -> dict[str, dict]:
    """Finished records of a runs.jsonl by id.

    A damaged line (a kill mid-write, binary garbage, a bad line in the middle) is
    skipped with a warning naming its line number, and the file is rewritten without
    it; those runs are run again.
    """
    if not path.is_file():
        return {}
    with os_errors(path, "read"):
        text = path.read_bytes().decode("utf-8", errors="replace")
    records, good, bad = {}, [], []
    for number, line in enumerate(text.splitlines(), start=1):
        try:
            rec = json.loads(line)
            if not isinstance(rec, dict) or not isinstance(rec.get("id"), str):
                raise TypeError
            records[rec["id"]] = rec
            good.append(line)
        except (json.JSONDecodeError, KeyError, TypeError):
            bad.append(number)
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


def _connect(Client, address: str):
    """A Dask client, with a hard timeout (an address that answers with something else,
    an HTTP server say, would otherwise hang) and a wait for at least one worker."""
    import concurrent.futures as cf

    pool = cf.ThreadPoolExecutor(1)
    future = pool.submit(Client, address, timeout=f"{DASK_CONNECT_S:g}s")
    try:
        client = future.result(timeout=DASK_CONNECT_S + 5)
    except cf.TimeoutError:
        pool.shutdown(wait=False, cancel_futures=True)
        raise ScaraPinError(f"the address {address!r} did not answer as a Dask scheduler "
                            f"within {DASK_CONNECT_S + 5:g} s; is it a scheduler "
                            "(tcp://host:8786)?") from None
    except Exception as exc:  # noqa: BLE001 - any connection failure
        pool.shutdown(wait=False)
        raise ScaraPinError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from None
    pool.shutdown(wait=False)
    if not client.scheduler_info().get("workers"):
        import sys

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


def _executor(workers: int | None, dask: str | None):
    """A function mapping sweep points to an iterator of records (as they complete), on
    a local process pool or a Dask cluster."""
    if dask is not None:
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise ScaraPinError("--dask needs the 'distributed' package: pip install "
                                "'scara-pin[dask]'") from None
        client = _connect(Client, dask)

        def run(tasks):
            futures = client.map(sweep_task, tasks, pure=False)
            try:
                for fut in as_completed(futures):
                    try:
                        yield fut.result()
                    except Exception as exc:  # noqa: BLE001 - the cluster, not a run
                        raise ScaraPinError(
                            f"the Dask cluster at {dask!r} failed mid-sweep "
                            f"({type(exc).__name__}: {exc}); the finished runs are kept, "
                            "run the sweep again to resume") from None
            finally:
                with contextlib.suppress(Exception):
                    client.close(timeout=5)
        return run
    from concurrent.futures import as_completed as done

    from .processes import worker_pool

    n = (os.cpu_count() or 1) if workers is None else workers

    def run(tasks):
        if n <= 1:
            for params in tasks:
                yield sweep_task(params)
            return
        with worker_pool(n) as pool:
            for fut in done([pool.submit(sweep_task, p) for p in tasks]):
                yield fut.result()
    return run


def run_sweep(scenario: Scenario, out: str | Path, *, workers: int | None = None,
              dask: str | None = None, progress: Callable[[str], None] | None = None,
              figures: bool = True) -> Path:
    """Run (or resume) a sweep into ``out``; returns the results table path.

    Each run is one task (on the local pool or Dask); its record is written to
    ``runs.jsonl`` as it completes. The folder is locked while the sweep runs.
    """
    note = progress or (lambda m: None)
    runs = scenario.runs()
    fingerprint = scenario.fingerprint()
    out = check_folder_target(out, kind="sweep", force=False, resume=True)
    meta = out / "scenario.json"
    if out.is_dir() and any(out.iterdir()):
        if _fingerprint_of(meta) != fingerprint:
            raise ScaraPinError(f"{out} holds the sweep of another scenario; choose another "
                                "--out (a folder of this scenario resumes)")
    executor = _executor(workers, dask)  # contacts the scheduler before any folder exists
    with os_errors(out):
        out.mkdir(exist_ok=True)
    with FolderLock(out):
        mark_folder(out, "sweep")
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
        finished = 0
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


def _fingerprint_of(meta: Path) -> str | None:
    """The fingerprint recorded in a sweep folder's scenario.json (None if unreadable)."""
    try:
        data = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data.get("fingerprint") if isinstance(data, dict) else None


def _short(params: dict) -> str:
    return " ".join(f"{k}={v}" for k, v in params.items() if k not in ("conventions",))


def results_table(scenario: Scenario, records: dict[str, dict]) -> tuple[list[str], list[list]]:
    """One row per run in scenario order: its inputs, status, metrics and error."""
    runs = scenario.runs()
    inputs = sorted({k for r in runs for k in r})
    metrics = list(METRIC_COLUMNS)
    for rec in records.values():  # robots with more joints add columns
        metrics += [k for k in rec.get("metrics", {}) if k not in metrics]
    cols = ["index", "id", *inputs, "status", *metrics, "error"]
    rows = []
    for i, params in enumerate(runs):
        rec = records.get(run_id(params))
        if rec is None:
            continue
        m = rec.get("metrics", {})
        rows.append([i, rec["id"], *(params.get(k) for k in inputs), rec["status"],
                     *(m.get(c) for c in metrics), rec.get("error") or None])
    return cols, rows


def write_results(scenario: Scenario, out: Path, records: dict[str, dict], *,
                  figures: bool = True) -> Path:
    """results.csv, results.json, summary.md (and figures), each written whole."""
    import csv

    cols, rows = results_table(scenario, records)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(cols)
    w.writerows([["" if v is None else v for v in r] for r in rows])  # CSV: empty
    write_text(out / "results.csv", buf.getvalue())
    units: dict[str, str] = {}
    for rec in records.values():
        for k, u in rec.get("units", {}).items():
            units[k] = u if units.get(k, u) == u else "the joint's unit (differs by robot)"
    write_text(out / "results.json",
               json.dumps({"units": units, "rows": [dict(zip(cols, r, strict=True))
                                                     for r in rows]}, indent=1,
                          allow_nan=False))
    write_text(out / "summary.md", summary_markdown(scenario, cols, rows))
    if figures:
        summary_figures(out, cols, rows)
    return out / "results.csv"


def _stability(cols, rows) -> tuple[list[list], list[str]]:
    """(controller, rate, gain scales..., stable runs, runs) per group, and the gain columns."""
    idx = {c: i for i, c in enumerate(cols)}
    groups: dict[tuple, list] = {}
    gain_cols = [c for c in cols if c.startswith("gain_scale.")]
    for r in rows:
        key = (r[idx["controller"]], r[idx["control_rate"]] if "control_rate" in idx else "",
               *(r[idx[c]] for c in gain_cols))
        groups.setdefault(key, []).append(r[idx["status"]])
    return [[*k, sum(s == "ok" for s in v), len(v)] for k, v in groups.items()], gain_cols


def summary_markdown(scenario: Scenario, cols, rows) -> str:
    idx = {c: i for i, c in enumerate(cols)}
    ok = [r for r in rows if r[idx["status"]] == "ok"]
    lines = [f"# Sweep '{scenario.name}'", "", f"{len(rows)} runs: {len(ok)} ok, "
             f"{sum(r[idx['status']] == 'diverged' for r in rows)} diverged, "
             f"{sum(r[idx['status']] == 'failed' for r in rows)} failed.", "",
             "## Stability (runs that completed without diverging)", "",
             "| controller | control rate [Hz] | gain scales | stable runs |", "|---|---|---|---|"]
    stab, gain_cols = _stability(cols, rows)
    for s in stab:
        gains = ", ".join(f"{c.split('.')[1]} x{v}" for c, v in zip(gain_cols, s[2:-2],
                                                                     strict=True)) or "thesis"
        rate = s[1] if s[1] not in ("", None) else "continuous"
        verdict = "stable" if s[-2] == s[-1] else ("unstable" if s[-2] == 0 else "partly")
        lines.append(f"| {s[0]} | {rate} | {gains} | {s[-2]}/{s[-1]} ({verdict}) |")
    lines += ["", "## Worst cases (largest RMS error of joint 2)", ""]
    worst = sorted(ok, key=lambda r: -float(r[idx["e2_rms"]]))[:5]
    inputs = [c for c in cols[2:idx["status"]]]
    lines.append("| " + " | ".join(inputs) + " | e2 RMS | peak u |")
    lines.append("|" + "---|" * (len(inputs) + 2))
    for r in worst:
        peak = max(float(r[idx[f"u{j}_peak"]]) for j in range(1, 5))
        lines.append("| " + " | ".join(str(r[idx[c]]) for c in inputs)
                     + f" | {float(r[idx['e2_rms']]):.3e} | {peak:.3g} |")
    failed = [r for r in rows if r[idx["status"]] != "ok"]
    if failed:
        lines += ["", "## Runs that did not finish", ""]
        lines += [f"- run {r[0]} ({r[idx['status']]}): {r[idx['error']]}" for r in failed[:20]]
    return "\n".join(lines) + "\n"


def summary_figures(out: Path, cols, rows) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    idx = {c: i for i, c in enumerate(cols)}
    ok = [r for r in rows if r[idx["status"]] == "ok"]
    if not ok:
        return
    (out / "figures").mkdir(exist_ok=True)
    controllers = sorted({r[idx["controller"]] for r in ok})
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, metric, label in ((axes[0], "e2_rms", "RMS error of joint 2 [rad or m]"),
                              (axes[1], "contour_mean", "mean contour error [m]")):
        data = [[float(r[idx[metric]]) for r in ok if r[idx["controller"]] == c]
                for c in controllers]
        for k, values in enumerate(data):
            if len(values) >= MIN_BOX_RUNS:  # a distribution only where there are enough
                ax.boxplot([values], positions=[k], widths=0.5)
            ax.plot(np.full(len(values), k) + np.linspace(-0.15, 0.15, len(values)), values,
                    "o", ms=4, alpha=0.6, color="tab:blue")
        ax.set_xticks(range(len(controllers)), controllers, fontsize=9)
        ax.set_xlabel("controller", fontsize=9)
        ax.set_yscale("log")
        ax.set_ylabel(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"runs per controller (box plots where there are >= {MIN_BOX_RUNS} runs)",
                 fontsize=10)
    fig.tight_layout()
    _save(fig, out / "figures" / "distributions.png")
    # the worst cases: the runs with the largest RMS error of joint 2, and what they were
    inputs = [c for c in cols[2:idx["status"]]
              if len({str(r[idx[c]]) for r in ok}) > 1]  # the inputs that vary
    worst = sorted(ok, key=lambda r: -float(r[idx["e2_rms"]]))[:10]
    fig, ax = plt.subplots(figsize=(11, 0.6 * len(worst) + 1.5))
    def show(v):
        return f"{v:.3g}" if isinstance(v, float) else str(v)

    import textwrap

    labels = ["\n".join(textwrap.wrap(", ".join(f"{c}={show(r[idx[c]])}" for c in inputs)
                                      or f"run {r[0]}", 60)) for r in worst]
    ax.barh(range(len(worst)), [float(r[idx["e2_rms"]]) for r in worst], color="tab:red")
    ax.set_yticks(range(len(worst)), labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("RMS error of joint 2 [rad or m, the joint's unit]", fontsize=9)
    ax.set_title(f"the {len(worst)} worst runs", fontsize=10)
    fig.tight_layout()
    _save(fig, out / "figures" / "worst_cases.png")


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    try:
        write_file(path, lambda fh: fig.savefig(fh, format="png", dpi=100, bbox_inches="tight"),
                   overwrite=True)
    finally:
        plt.close(fig)
