"""The comparison report: sections of text, tables and figures, written whole.

A section is a module of :mod:`scara_pin.output.sections` (``build(ctx) -> Section``);
``comparisons/<key>.py`` runs one alone.
:func:`write_report` runs the sections into a temporary folder beside the
target, writes ``report.md``, ``report.html`` (figures embedded), ``figures/*.png``
and every table as ``tables/*.csv`` and ``tables/*.json``, then moves the folder
into place in one rename (:func:`scara_pin.io.write_folder`): an interrupted or
failed run leaves nothing behind, and ``force`` replaces only a report folder.
Figures are drawn by :mod:`scara_pin.output.figures`.
"""

from __future__ import annotations

import argparse
import base64
import html
import importlib
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .experiments import run_many
from .io import check_folder_target, os_errors, write_folder
from .output.document import (  # noqa: F401 - the document model, re-exported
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
from .output.figures import render_png
from .params import ScaraPinError
from .sim.spec import DEFAULT_DT

#: The sections of the default report, in order (files in comparisons/).
SECTIONS = ("models", "equations", "dynamics_comparison", "study", "beyond", "robustness",
            "fair", "digital", "conclusions")


# ------------------------------------------------------------------ context
class ReportContext:
    """What a section script gets: the output folder, the mode, and helpers."""

    def __init__(self, out: Path, *, quick: bool = False, workers: int | None = None,
                 progress: Callable[[str], None] | None = None) -> None:
        self.out = out
        self.quick = quick
        self.workers = workers
        self._progress = progress or (lambda msg: None)
        self._runs: dict = {}
        self.tables: list[Table] = []
        self.findings: list[str] = []
        #: what a section computed for later ones (the conclusions read it)
        self.shared: dict[str, Any] = {}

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

    def checked_runs(self, specs) -> tuple[list, list]:
        """(runs at the specs' steps, the same runs at a quarter of the step)."""
        fine = [s.replace(dt=(s.dt or DEFAULT_DT[s.conventions]) / 4) for s in specs]
        both = self.runs([*specs, *fine])
        return both[:len(specs)], both[len(specs):]

    def runs(self, specs, *, failures: str = "raise") -> list:
        """Simulate ``specs`` (cached by value), on the context's process pool; with
        ``failures="record"`` a failed run is a :class:`~scara_pin.experiments.Failure`."""
        todo = [s for s in dict.fromkeys(specs) if s not in self._runs]
        if todo:
            t0 = time.perf_counter()
            results = run_many(todo, workers=self.workers, failures=failures)
            self._runs.update(zip(todo, results, strict=True))
            self.note(f"  {len(todo)} simulations in {time.perf_counter() - t0:.1f} s")
        return [self._runs[s] for s in specs]


# ------------------------------------------------------------------ writing
def _md_blocks(section: Section, level: int) -> list[str]:
    out = [f"{'#' * level} {section.title}", ""]
    for b in section.blocks:
        if isinstance(b, Text):
            out += [b.body, ""]
        elif isinstance(b, Table):
            out += [b.markdown(), ""]
        elif isinstance(b, Figure):
            out += [f"![{b.caption}]({b.path})", "", f"*{b.caption}*", ""]
        elif isinstance(b, Link):
            out += [f"[{b.label}]({b.path})", ""]
    for sub in section.subsections:
        out += _md_blocks(sub, level + 1)
    return out


def _inline(text: str) -> str:
    parts = html.escape(text).split("`")
    return "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))


def _html_blocks(section: Section, level: int, root: Path) -> list[str]:
    out = [f"<h{level} id='{section.key}'>{html.escape(section.title)}</h{level}>"]
    for b in section.blocks:
        if isinstance(b, Text):
            for para in b.body.split("\n\n"):
                if para.lstrip().startswith("- "):
                    items = "".join(f"<li>{_inline(x.strip()[2:])}</li>"
                                    for x in para.strip().splitlines())
                    out.append(f"<ul>{items}</ul>")
                else:
                    out.append(f"<p>{_inline(para)}</p>")
        elif isinstance(b, Table):
            out.append(f"<div class=\"scroll\">{b.html()}</div>")
        elif isinstance(b, Figure):
            data = base64.b64encode((root / b.path).read_bytes()).decode()
            out.append(f"<figure><img src='data:image/png;base64,{data}' "
                       f"alt='{html.escape(b.caption)}'><figcaption>{html.escape(b.caption)}"
                       f"</figcaption></figure>")
        elif isinstance(b, Link):
            out.append(f"<p><a href='{html.escape(b.path)}'>{html.escape(b.label)}</a></p>")
    for sub in section.subsections:
        out += _html_blocks(sub, level + 1, root)
    return out


_CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:.85em}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:left}th{background:#f3f3f3}
td.num{text-align:right;white-space:nowrap;font-variant-numeric:tabular-nums}
.scroll{overflow-x:auto}
caption{caption-side:bottom;font-style:italic;text-align:left;padding:.3em 0}
figure{margin:1em 0}img{max-width:100%}figcaption{font-style:italic;font-size:.9em}
code{background:#f4f4f4;padding:0 .2em}nav a{margin-right:1em}"""


def render(sections: Sequence[Section], root: Path, title: str, preamble: str,
           findings: Sequence[str] = ()) -> None:
    """Write ``report.md`` and ``report.html`` for ``sections`` into ``root``."""
    md = [f"# {title}", "", preamble, ""]
    if findings:
        md += ["## Key findings", ""] + [f"- {f}" for f in findings] + [""]
    for s in sections:
        md += _md_blocks(s, 2)
    (root / "report.md").write_text("\n".join(md))
    nav = "".join(f"<a href='#{s.key}'>{html.escape(s.title)}</a>" for s in sections)
    body = [f"<h1>{html.escape(title)}</h1>", f"<p>{_inline(preamble)}</p>", f"<nav>{nav}</nav>"]
    if findings:
        items = "".join(f"<li>{_inline(f)}</li>" for f in findings)
        body.append(f"<h2 id='findings'>Key findings</h2><ul>{items}</ul>")
    for s in sections:
        body += _html_blocks(s, 2, root)
    (root / "report.html").write_text(
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{_CSS}</style></head><body>{''.join(body)}</body></html>")


def load_section(key: str):
    """The section module ``scara_pin.output.sections.<key>`` (in the package, so that
    the report builds from an installed wheel)."""
    if key not in SECTIONS:
        raise ScaraPinError(f"unknown report section {key!r}: expected one of "
                            f"{', '.join(SECTIONS)}")
    return importlib.import_module(f"scara_pin.output.sections.{key}")


def write_report(out: str | Path, *, sections: Sequence[str] = SECTIONS, quick: bool = False,
                 force: bool = False, workers: int | None = None,
                 progress: Callable[[str], None] | None = None,
                 title: str = "scara-pin: the R-P-R-R SCARA variant versus the standard SCARA"
                 ) -> Path:
    """Build the report into ``out`` (whole or not at all). Returns the folder."""
    note = progress or (lambda m: None)
    t0 = time.perf_counter()
    check_folder_target(out, kind="report", force=force)

    def build(tmp: Path) -> None:
        with os_errors(out):  # a full disk or a vanished folder: one line
            ctx = ReportContext(tmp, quick=quick, workers=workers, progress=note)
            built = []
            for i, key in enumerate(sections):
                module = load_section(key)
                note(f"[{i + 1}/{len(sections)}] {key}: {module.__doc__.splitlines()[0]}")
                built.append(module.build(ctx))
            mode = "quick (reduced set)" if quick else "full"
            preamble = (f"Generated by scara-pin ({mode} run, "
                        f"{time.strftime('%Y-%m-%d %H:%M')}, {time.perf_counter() - t0:.0f} s). "
                        "Every table is also in `tables/` as CSV and JSON; figures are in "
                        "`figures/`.")
            render(built, tmp, title, preamble, ctx.findings)

    out = write_folder(out, build, kind="report", force=force)
    note(f"report written to {out} in {time.perf_counter() - t0:.1f} s")
    return out


def section_main(key: str, argv=None) -> int:
    """Command line of one comparison script: ``python comparisons/<key>.py --out DIR``."""
    ap = argparse.ArgumentParser(description=f"Build the '{key}' section of the report alone.")
    ap.add_argument("--out", required=True, help="output folder (must not exist)")
    ap.add_argument("--quick", action="store_true", help="reduced set")
    ap.add_argument("--force", action="store_true", help="replace an existing --out")
    args = ap.parse_args(argv)
    try:
        write_report(args.out, sections=[key], quick=args.quick, force=args.force,
                     progress=lambda m: print(m, file=sys.stderr),
                     title=f"scara-pin report section: {key}")
    except ScaraPinError as exc:
        print(f"{key}: error: {exc}", file=sys.stderr)
        return 2
    return 0
