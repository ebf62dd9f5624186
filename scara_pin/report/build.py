"""The comparison report: sections of text, tables and figures, written whole.

A section is a module of :mod:`scara_pin.report.sections` (``build(ctx) -> Section``);
``comparisons/<key>.py`` runs one alone.
:func:`write_report` runs the sections into a temporary folder beside the
target, writes ``report.md``, ``report.html`` (figures embedded), ``figures/*.png``,
every table as ``tables/*.csv`` and ``tables/*.json``, and ``timings.json`` (each
section's time and its builder's CPU time [s], the total and the distinct runs), then
moves the folder into place in one rename (:func:`scara_pin.core.io.write_folder`): an
interrupted or failed run leaves nothing behind, and ``force`` replaces only a report
folder. The kernels are compiled first (:func:`~scara_pin.sweeps.warmup.warm_up`); the
sections of :data:`SECOND_PROCESS` are built in a forked process beside the others, each
half simulating in its own process (with a pool of its own only on more than two cores).
Figures are drawn by :mod:`scara_pin.sim.figures`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.document import (  # noqa: F401 - the document model, re-exported
    CONVERGENCE_FLOORS,
    CONVERGENCE_RTOL,
    MARK,
    Figure,
    Link,
    Section,
    Table,
    Text,
    converged,
)
from ..core.errors import ScaraPinError
from ..core.io import check_folder_target, os_errors, write_folder
from ..core.processes import ForkedCall, can_fork
from ..sim.batch import run_many
from ..sim.figures import render_png
from ..sim.options import DEFAULT_DT
from ..sweeps.warmup import warm_up
from .handoff import HANDOFFS
from .render import render

#: The sections of the default report, in order (files in comparisons/).
SECTIONS = ("models", "equations", "dynamics_comparison", "study", "beyond", "robustness",
            "fair", "digital", "cycle", "conclusions", "design")
#: Sections built in a second process beside the others (each half then keeps both cores
#: busy while the other draws, writes or designs gains): they share no run with the rest,
#: so each distinct run is still simulated once (``timings.json`` counts any run
#: simulated in both), and the halves take about as long.
SECOND_PROCESS = ("fair", "cycle")
#: Sections that read what every earlier section handed on (:mod:`.handoff`): built last.
READS_ALL = ("conclusions",)


# ------------------------------------------------------------------ context
class ReportContext:
    """What a section script gets: the output folder, the mode, and helpers."""

    def __init__(self, out: Path, *, quick: bool = False, workers: int | None = None,
                 progress: Callable[[str], None] | None = None, design: bool = False) -> None:
        self.out = out
        self.quick = quick
        #: the design studies' heavier parts (sizing, the full design map): ``--design``
        self.design = design
        self.workers = workers
        self._progress = progress or (lambda msg: None)
        self._runs: dict = {}
        self.tables: list[Table] = []
        self.findings: list[str] = []
        self.answers: list[str] = []
        #: what sections handed on, by record type (:mod:`scara_pin.report.handoff`)
        self.handoffs: dict[type, Any] = {}

    def hand_on(self, record) -> None:
        """Hand ``record`` (one of :data:`~scara_pin.report.handoff.HANDOFFS`) to the
        sections built after this one."""
        if type(record) not in HANDOFFS:
            raise ScaraPinError(f"a section hands on one of "
                                f"{', '.join(h.__name__ for h in HANDOFFS)}, not a "
                                f"{type(record).__name__}")
        self.handoffs[type(record)] = record

    def handed(self, kind: type):
        """The record of type ``kind`` an earlier section handed on, or None if that
        section was not built."""
        return self.handoffs.get(kind)

    def answer(self, text: str) -> None:
        """One of the answers that open the report: one sentence with its number, its
        condition and its margin, and the section that holds the evidence."""
        self.answers.append(text)

    def finding(self, text: str) -> None:
        """A one-sentence key finding, listed at the top of the report."""
        self.findings.append(text)

    def note(self, message: str) -> None:
        self._progress(message)

    def table(self, name: str, columns: list[str], rows: list[list[Any]], caption: str = "",
              fmt: str = "{:.4g}", *, units: list[str | None] | None = None,
              fine: list[list[Any]] | None = None, reason: str = "") -> Table:
        """A table, saved as CSV and JSON; with ``fine`` (the rows from runs at dt/4) its
        unconverged values are marked (see :class:`Table`)."""
        t = Table(name, columns, rows, caption, fmt, units, fine, reason)
        t.save(self.out / "tables")
        self.tables.append(t)
        return t

    def figure(self, name: str, draw: Callable, caption: str, *, size=(8, 5)) -> Figure:
        """Render ``draw(fig)`` to ``figures/<name>.png``; names the figure on failure."""
        render_png(self.out / "figures" / f"{name}.png", draw, size=size)
        return Figure(f"figures/{name}.png", caption)

    def checked_runs(self, specs, *, failures: str = "raise") -> tuple[list, list]:
        """(runs at the specs' steps, the same runs at a quarter of the step: see
        :func:`quarter_step`)."""
        fine = [quarter_step(s) for s in specs]
        both = self.runs([*specs, *fine], failures=failures)
        return both[:len(specs)], both[len(specs):]

    def cached_runs(self) -> dict:
        """Every run simulated so far, by its spec (each distinct spec once)."""
        return dict(self._runs)

    def runs(self, specs, *, failures: str = "raise") -> list:
        """Simulate ``specs`` (cached by value), on the context's process pool; with
        ``failures="record"`` a failed run is a :class:`~scara_pin.sim.batch.Failure`."""
        todo = [s for s in dict.fromkeys(specs) if s not in self._runs]
        if todo:
            warm_up(self.note)  # compile here once, not in every worker
            t0 = time.perf_counter()
            results = run_many(todo, workers=self.workers, failures=failures)
            self._runs.update(zip(todo, results, strict=True))
            self.note(f"  {len(todo)} simulations in {time.perf_counter() - t0:.1f} s")
        return [self._runs[s] for s in specs]


def quarter_step(spec):
    """``spec`` at a quarter of the step it integrates with: dt, or under sampled-data
    control the step that divides the sample period (Tc / ceil(Tc / dt), which a plain
    dt / 4 would refine by only 2 when dt exceeds Tc)."""
    dt = spec.dt or DEFAULT_DT[spec.conventions]
    if spec.control_rate is not None:
        Tc = 1.0 / spec.control_rate
        dt = Tc / math.ceil(Tc / dt - 1e-9)
    return spec.replace(dt=dt / 4)


def load_section(key: str):
    """The section module ``scara_pin.report.sections.<key>`` (in the package, so that
    the report builds from an installed wheel)."""
    if key not in SECTIONS:
        raise ScaraPinError(f"unknown report section {key!r}: expected one of "
                            f"{', '.join(SECTIONS)}")
    return importlib.import_module(f"scara_pin.report.sections.{key}")


def write_report(out: str | Path, *, sections: Sequence[str] = SECTIONS, quick: bool = False,
                 force: bool = False, workers: int | None = None, design: bool = False,
                 progress: Callable[[str], None] | None = None,
                 title: str = "scara-pin: the R-P-R-R SCARA variant versus the standard SCARA"
                 ) -> Path:
    """Build the report into ``out`` (whole or not at all). Returns the folder."""
    note = progress or (lambda m: None)
    t0 = time.perf_counter()
    check_folder_target(out, kind="report", force=force)

    def build(tmp: Path) -> None:
        with os_errors(out):  # a full disk or a vanished folder: one line
            ctx = ReportContext(tmp, quick=quick, workers=workers, progress=note,
                                design=design)
            warm_up(note)  # before any fork: every process inherits the compiled kernels
            order = list(sections)
            second = [k for k in order if k in SECOND_PROCESS]
            first = [k for k in order if k not in SECOND_PROCESS and k not in READS_ALL]
            split = bool(second and first) and workers != 1 and can_fork()
            if split:  # the two halves share the cores: a pool each only on more cores
                ctx.workers = max(1, (workers or os.cpu_count() or 1) // 2)
            child = ForkedCall(_build_part, ctx, second, order) if split else None
            try:
                parts = _build_part(ctx, first if split else
                                    [k for k in order if k not in READS_ALL], order)[0]
                theirs: list = []
                if child is not None:
                    done, handed, theirs = child.result()
                    parts.update(done)
                    ctx.handoffs.update(handed)
                parts.update(_build_part(ctx, [k for k in order if k in READS_ALL], order)[0])
            finally:
                if child is not None:
                    child.cancel()
            mode = "quick (reduced set)" if quick else "full"
            preamble = (f"Generated by scara-pin ({mode} run, "
                        f"{time.strftime('%Y-%m-%d %H:%M')}, {time.perf_counter() - t0:.0f} s). "
                        "Every table is also in `tables/` as CSV and JSON; figures are in "
                        "`figures/`.")
            render([parts[k].section for k in order], tmp, title, preamble,
                   [f for k in order for f in parts[k].findings],
                   [a for k in order for a in parts[k].answers])
            (tmp / "timings.json").write_text(json.dumps(
                {"sections_s": {k: parts[k].seconds for k in order},
                 "sections_cpu_s": {k: parts[k].cpu_seconds for k in order},
                 "total_s": time.perf_counter() - t0, "processes": 2 if split else 1,
                 "simulations": len(set(ctx.cached_runs()) | set(theirs)),
                 "simulated_twice": len(set(ctx.cached_runs()) & set(theirs)),
                 "quick": quick}, indent=1))

    out = write_folder(out, build, kind="report", force=force)
    note(f"report written to {out} in {time.perf_counter() - t0:.1f} s")
    return out


@dataclass
class _Built:
    """One section as built: the section, the findings it added, its time and the CPU
    time of the process that built it (not of its workers) [s]."""

    section: Section
    findings: list[str]
    seconds: float
    cpu_seconds: float
    answers: list[str]


def headline(doc: str) -> str:
    """A docstring's first sentence, whole (its lines joined): a progress line that ends
    where its sentence does."""
    text = " ".join((doc or "").split())
    end = text.find(". ")
    return text if end < 0 else text[:end + 1]


def _build_part(ctx: ReportContext, keys: Sequence[str], order: Sequence[str]):
    """Build ``keys`` in order into ``ctx``; returns ({key: _Built}, the records they
    handed on, the specs simulated), the value a second process sends back."""
    parts, handed_before = {}, set(ctx.handoffs)
    for key in keys:
        module = load_section(key)
        note = f"[{order.index(key) + 1}/{len(order)}] {key}: {headline(module.__doc__)}"
        ctx.note(note)
        t1, c1, n_findings = time.perf_counter(), time.process_time(), len(ctx.findings)
        n_answers = len(ctx.answers)
        section = module.build(ctx)
        parts[key] = _Built(section, ctx.findings[n_findings:], time.perf_counter() - t1,
                            time.process_time() - c1, ctx.answers[n_answers:])
    handed = {k: v for k, v in ctx.handoffs.items() if k not in handed_before}
    return parts, handed, list(ctx.cached_runs())


def section_main(key: str, argv=None) -> int:
    """Command line of one comparison script: ``python comparisons/<key>.py --out DIR``."""
    ap = argparse.ArgumentParser(description=f"Build the '{key}' section of the report alone.")
    ap.add_argument("--out", required=True, help="output folder (must not exist)")
    ap.add_argument("--quick", action="store_true", help="reduced set")
    ap.add_argument("--force", action="store_true", help="replace an existing --out")
    ap.add_argument("--design", action="store_true",
                    help="the design studies in full (section 11: sizing, the full map)")
    args = ap.parse_args(argv)
    try:
        write_report(args.out, sections=[key], quick=args.quick, force=args.force,
                     design=args.design,
                     progress=lambda m: print(m, file=sys.stderr),
                     title=f"scara-pin report section: {key}")
    except ScaraPinError as exc:
        print(f"{key}: error: {exc}", file=sys.stderr)
        return 2
    return 0
