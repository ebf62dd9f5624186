"""A sweep's results and their outputs: the results table (CSV with units in its
header, JSON with a units map), the Markdown summary and the figures
(:mod:`scara_pin.sim.figures`).

:class:`SweepResults` is what :func:`scara_pin.sweeps.sweep.run_sweep` returns and what
:func:`read_results` loads from a sweep folder: one row per run (inputs, status,
metrics, error), the units, and ``plot()``.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

from ..core.document import Table, data_frame
from ..core.errors import ScaraPinError
from ..core.io import write_text
from ..metrics.tracking import flat_metric_names
from ..model.actuators import ROLES
from ..sim.figures import plot_sweep, plot_worst_runs, save_png
from ..sim.spec import PARAMETER_UNITS
from .scenario import Scenario, run_id

#: Metric columns of a SCARA sweep, by joint role (other robots add theirs after these).
METRIC_COLUMNS: list[str] = flat_metric_names(ROLES)
#: The unit written for a joint metric whose joint is revolute in one robot and
#: prismatic in another: only robots other than the SCARAs, whose columns are by joint
#: number (a SCARA's are by role, one unit each).
MIXED_UNIT = "the joint's unit (differs by robot)"
#: The metric the summary ranks its worst runs by: the tool's distance from the path
#: [m], one unit and one meaning on every robot.
WORST_BY = "contour_mean"


@dataclass(frozen=True)
class SweepResults:
    """The results of a sweep: one row per run in scenario order.

    Attributes
    ----------
    name : the scenario's name
    folder : the sweep folder (``results.csv``, ``results.json``, ``summary.md``)
    columns : index, id, the inputs, status, the metrics, error
    rows : one tuple per run, in the order of ``columns``; missing values are None
    units : column -> unit, for the inputs and metrics that have one (MIXED_UNIT for a
        joint metric whose unit differs between the sweep's robots)
    robot_units : robot -> column -> unit, the units of each robot's metrics
    """

    name: str
    folder: Path
    columns: tuple[str, ...]
    rows: tuple[tuple, ...]
    units: dict[str, str]
    robot_units: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def csv_path(self) -> Path:
        return self.folder / "results.csv"

    @property
    def inputs(self) -> list[str]:
        """The input columns (between id and status)."""
        return list(self.columns[2:self.columns.index("status")])

    def records(self) -> list[dict]:
        """The rows as dicts, column -> value."""
        return [dict(zip(self.columns, r, strict=True)) for r in self.rows]

    def ok_rows(self) -> list[dict]:
        """The records of the runs that finished."""
        return [r for r in self.records() if r["status"] == "ok"]

    def column(self, name: str) -> list:
        """The values of one column, run by run."""
        if name not in self.columns:
            raise ScaraPinError(f"no column {name!r}; the columns are "
                                f"{', '.join(self.columns)}")
        k = self.columns.index(name)
        return [r[k] for r in self.rows]

    def unit(self, column: str, robot: str | None = None) -> str:
        """The unit of a column ("" if it has none), for one robot's runs if given."""
        if robot is not None and column in self.robot_units.get(robot, {}):
            return self.robot_units[robot][column]
        return self.units.get(column, "")

    def groups(self, column: str) -> dict[str | None, list[dict]]:
        """The finished runs in groups of one unit for ``column``: all together (key None)
        when the unit is the same throughout, else one group per robot. Values of
        different units are never compared, ranked or drawn on one axis."""
        ok = [r for r in self.ok_rows() if r.get(column) is not None]
        if self.units.get(column) != MIXED_UNIT:
            return {None: ok}
        out: dict[str | None, list[dict]] = {}
        for r in ok:
            out.setdefault(r["robot"], []).append(r)
        return out

    def header(self) -> list[str]:
        """The CSV header: ``e_base_rms [rad]``, ``payload [kg]``, ``status``."""
        return [f"{c} [{self.units[c]}]" if c in self.units else c for c in self.columns]

    def plot(self, *, metrics=(("contour_mean", "mean contour error"),
                               ("yaw_rms", "RMS yaw error of the tool"))):
        """A matplotlib Figure: each metric per controller, every run a point."""
        if not self.ok_rows():
            raise ScaraPinError(f"sweep {self.name!r} has no finished run to plot")
        return plot_sweep(self, metrics=metrics)

    #: Rows a notebook shows before it says how many more there are.
    HTML_ROWS = 50

    def _repr_html_(self) -> str:
        """The runs as an HTML table with units (the first :attr:`HTML_ROWS`)."""
        cols = list(self.columns)
        units = [self.units.get(c) or None for c in cols]
        rows = [list(r) for r in self.rows[:self.HTML_ROWS]]
        more = len(self.rows) - len(rows)
        table = Table(self.name, cols, rows, repr(self)
                      + (f"; {more} more rows in {self.csv_path.name}" if more else ""),
                      fmt="{:.4g}", units=units).html()
        return f'<div style="overflow-x: auto">{table}</div>'  # wide sweeps scroll

    def to_pandas(self):
        """The runs as a pandas DataFrame, each column named with its unit (as the CSV)."""
        return data_frame(self.columns, self.rows,
                          [self.units.get(c) or None for c in self.columns])

    def __repr__(self) -> str:
        status = [r["status"] for r in self.records()]
        return (f"SweepResults({self.name!r}: {len(self.rows)} runs, "
                f"{status.count('ok')} ok, {status.count('diverged')} diverged, "
                f"{status.count('failed')} failed; {self.folder})")


def results_table(scenario: Scenario, records: dict[str, dict], folder: Path) -> SweepResults:
    """One row per finished record, in scenario order: inputs, status, metrics, error."""
    runs = scenario.runs()
    inputs = sorted({k for r in runs for k in r})
    metrics = list(METRIC_COLUMNS)
    for rec in records.values():  # robots with more joints add columns
        metrics += [k for k in rec.get("metrics", {}) if k not in metrics]
    cols = ("index", "id", *inputs, "status", *metrics, "error")
    rows = []
    for i, params in enumerate(runs):
        rec = records.get(run_id(params))
        if rec is None:
            continue
        m = rec.get("metrics", {})
        rows.append((i, rec["id"], *(params.get(k) for k in inputs), rec["status"],
                     *(m.get(c) for c in metrics), rec.get("error") or None))
    units = {k: PARAMETER_UNITS[k] for k in inputs if k in PARAMETER_UNITS}
    robot_units: dict[str, dict[str, str]] = {}
    for rec in records.values():
        robot = str(rec["inputs"].get("robot"))
        for k, u in rec.get("units", {}).items():
            if k in metrics:
                units[k] = u if units.get(k, u) == u else MIXED_UNIT
                robot_units.setdefault(robot, {})[k] = u
    return SweepResults(scenario.name, Path(folder), cols, tuple(rows), units, robot_units)


#: The files :func:`write_results` writes into a sweep folder (its manifest's part).
RESULT_FILES = ("results.csv", "results.json", "summary.md", "figures/distributions.png",
                "figures/worst_cases.png")


def write_results(scenario: Scenario, out: Path, records: dict[str, dict], *,
                  figures: bool = True) -> SweepResults:
    """results.csv, results.json, summary.md (and figures), each written whole."""
    res = results_table(scenario, records, out)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(res.header())
    w.writerows([["" if v is None else v for v in r] for r in res.rows])  # CSV: empty
    csv_name, json_name, md_name, dist_name, worst_name = RESULT_FILES
    write_text(out / csv_name, buf.getvalue())
    write_text(out / json_name,
               json.dumps({"name": res.name, "units": res.units,
                           "units_by_robot": res.robot_units, "rows": res.records()},
                          indent=1, allow_nan=False))
    write_text(out / md_name, summary_markdown(res))
    if figures and res.ok_rows():
        save_png(res.plot(), out / dist_name)
        save_png(plot_worst_runs(res), out / worst_name)
    return res


def read_results(folder: str | Path) -> SweepResults:
    """The results of the sweep in ``folder`` (its ``results.json``).

    folder : the sweep's output folder
    """
    folder = Path(folder)
    path = folder / "results.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        rows = data["rows"]
        columns = tuple(rows[0]) if rows else ("index", "id", "status", "error")
        return SweepResults(data.get("name", folder.name), folder, columns,
                            tuple(tuple(r[c] for c in columns) for r in rows),
                            dict(data["units"]), dict(data.get("units_by_robot", {})))
    except FileNotFoundError:
        raise ScaraPinError(f"{folder} holds no sweep results ({path.name} is missing); "
                            "run the sweep first") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ScaraPinError(f"{path} is not a sweep's results file ({exc})") from None


def _stability(res: SweepResults) -> tuple[list[list], list[str]]:
    """(controller, rate, gain scales..., stable runs, runs) per group, and the gain columns."""
    groups: dict[tuple, list] = {}
    gain_cols = [c for c in res.columns if c.startswith("gain_scale.")]
    for r in res.records():
        key = (r["controller"], r.get("control_rate", ""), *(r[c] for c in gain_cols))
        groups.setdefault(key, []).append(r["status"])
    return [[*k, sum(s == "ok" for s in v), len(v)] for k, v in groups.items()], gain_cols


def summary_markdown(res: SweepResults) -> str:
    """The sweep's summary: counts, stability per group, worst cases, failures."""
    records = res.records()
    ok = res.ok_rows()
    status = [r["status"] for r in records]
    lines = [f"# Sweep '{res.name}'", "", f"{len(records)} runs: {len(ok)} ok, "
             f"{status.count('diverged')} diverged, {status.count('failed')} failed.", "",
             "## Stability (runs that completed without diverging)", "",
             "| controller | control rate [Hz] | gain scales | stable runs |", "|---|---|---|---|"]
    stab, gain_cols = _stability(res)
    for s in stab:
        gains = ", ".join(f"{c.split('.')[1]} x{v}" for c, v in zip(gain_cols, s[2:-2],
                                                                     strict=True)) or "thesis"
        rate = s[1] if s[1] not in ("", None) else "continuous"
        verdict = "stable" if s[-2] == s[-1] else ("unstable" if s[-2] == 0 else "partly")
        lines.append(f"| {s[0]} | {rate} | {gains} | {s[-2]}/{s[-1]} ({verdict}) |")
    peaks = [c for c in res.columns if c.endswith("_peak") and c.startswith("u_")]
    inputs = [f"{c} [{res.unit(c)}]" if res.unit(c) else c for c in res.inputs]
    worst_label = f"mean contour error [{res.unit(WORST_BY)}]"
    for robot, group in res.groups(WORST_BY).items():
        where = f" of {robot}" if robot is not None else ""
        lines += ["", f"## Worst cases{where} (largest mean contour error)", ""]
        worst = sorted(group, key=lambda r: -float(r[WORST_BY]))[:5]
        # per joint, each in its own unit: N m and N are never compared or summed
        lines.append("| " + " | ".join(inputs) + f" | {worst_label} | "
                     + " | ".join(f"peak abs u of the {c[2:-5]} [{res.unit(c, robot)}]"
                                  for c in peaks) + " |")
        lines.append("|" + "---|" * (len(inputs) + 1 + len(peaks)))
        for r in worst:
            lines.append("| " + " | ".join(str(r[c]) for c in res.inputs)
                         + f" | {float(r[WORST_BY]):.3e} | "
                         + " | ".join("" if r[c] is None else f"{float(r[c]):.3g}"
                                      for c in peaks) + " |")
    failed = [r for r in records if r["status"] != "ok"]
    if failed:
        lines += ["", "## Runs that did not finish", ""]
        lines += [f"- run {r['index']} ({r['status']}): {r['error']}" for r in failed[:20]]
    return "\n".join(lines) + "\n"
