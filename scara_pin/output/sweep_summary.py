"""A sweep's summary outputs: the results table (CSV and JSON with units), the
Markdown summary and its figures (matplotlib, imported here only)."""

from __future__ import annotations

import csv
import io
import json
import textwrap
from pathlib import Path

import numpy as np

from ..io import write_file, write_text
from ..scenario import Scenario, run_id

#: Metric columns of a SCARA sweep (robots with more joints add theirs after these).
METRIC_COLUMNS: list[str] = (
    [f"e{j}_{s}" for s in ("mean", "sd", "rms") for j in range(1, 5)]
    + [f"task_{a}_{s}" for s in ("mean", "sd") for a in "xyz"]
    + [f"u{j}_max" for j in range(1, 5)] + [f"u{j}_peak" for j in range(1, 5)]
    + ["contour_mean", "contour_max"] + [f"u{j}_chattering" for j in range(1, 5)]
)
#: Fewest runs per group for which the summary figure draws a box plot (else points).
MIN_BOX_RUNS = 8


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
