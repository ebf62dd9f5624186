"""The report's document model: tables (with units and convergence marks), figures,
text, links and sections. Sections build these; :mod:`scara_pin.report.build` renders them."""

from __future__ import annotations

import csv
import html
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ScaraPinError

# ------------------------------------------------------------------ blocks
#: A simulated value has converged when it changes between the run at dt and the run at
#: dt/4 by at most CONVERGENCE_RTOL of its value, or by at most the absolute floor of its
#: unit (a floor keeps values near zero from failing on round-off).
CONVERGENCE_RTOL = 0.01
CONVERGENCE_FLOORS = {"rad": 1e-5, "m": 1e-6, "N m": 0.05, "N": 0.05, "rad/s": 1e-3,
                      "m/s": 1e-4, "J": 0.01, "N m/s": 0.5, "N/s": 0.5, "1": 0.0}
MARK = "\u2020"  # dagger


def converged(value: float, fine: float, unit: str | None) -> bool:
    """Whether ``value`` (at dt) agrees with ``fine`` (at dt/4) within the tolerance."""
    floor = CONVERGENCE_FLOORS.get(unit or "1", 0.0)
    return abs(value - fine) <= max(CONVERGENCE_RTOL * abs(fine), floor)


#: A table with more rows than this is collapsed in HTML (a ``<details>`` block that opens
#: on a click); its CSV and JSON hold it whole.
COLLAPSE_ROWS = 30


@dataclass
class Table:
    """A table: ``columns`` names, ``rows`` of values, a caption; saved as CSV and JSON.

    ``units`` names each column's unit (None for labels). With ``fine`` (the same table
    from runs at a quarter of the step) the table quotes the dt/4 values (``rows``
    becomes ``fine``; the dt values are kept in ``coarse``), each with the uncertainty
    ``|x(dt) - x(dt/4)|`` (:meth:`uncertainty`: a bound on the dt/4 value's error for a
    method of order >= 1, by Richardson's estimate), and every number that has not
    converged (see :func:`converged`) is marked with a dagger, listed in ``marks`` and in
    the JSON.

    name : the table's name (its files' stem); columns : the column names
    rows : the rows; caption : one sentence; fmt : the number format
    units : per column, a unit or None; fine : the rows at dt/4; reason : the cause of the
    values that did not converge
    marks : (row, column, value, fine value) of each; coarse : the rows at dt, once checked
    """

    name: str
    columns: list[str]
    rows: list[list[Any]]
    caption: str = ""
    fmt: str = "{:.4g}"
    units: list[str | None] | None = None
    fine: list[list[Any]] | None = None
    reason: str = ""
    marks: list[tuple[int, int, float, float]] = field(default_factory=list)
    coarse: list[list[Any]] | None = None

    def __post_init__(self) -> None:
        width = len(self.columns)
        if self.units is not None and len(self.units) != width:
            raise ScaraPinError(f"table {self.name}: {len(self.units)} units for {width} "
                                "columns")
        for what, rows in (("row", self.rows), ("check row", self.fine or [])):
            for i, row in enumerate(rows):
                if len(row) != width:
                    raise ScaraPinError(f"table {self.name}: {what} {i + 1} has {len(row)} "
                                        f"values for {width} columns ({', '.join(self.columns)})")
        if self.fine is None:
            return
        if len(self.fine) != len(self.rows):
            raise ScaraPinError(f"table {self.name}: the check has {len(self.fine)} rows, "
                                f"the table {len(self.rows)}")
        units = self.units or [None] * len(self.columns)
        for i, (row, check) in enumerate(zip(self.rows, self.fine, strict=True)):
            for j, (v, w) in enumerate(zip(row, check, strict=True)):
                if isinstance(v, (float, np.floating)) and isinstance(w, (float, np.floating)):
                    if not converged(float(v), float(w), units[j]):
                        self.marks.append((i, j, float(v), float(w)))
        self.coarse, self.rows = self.rows, self.fine
        if self.caption and not self.caption.rstrip().endswith((".", "!", "?")):
            self.caption = self.caption.rstrip() + "."  # the note below is a sentence of its own
        if self.marks:
            self.caption += (f" Values at dt/4. {MARK} not converged: changes by more than "
                             f"{100 * CONVERGENCE_RTOL:g} % (and more than its unit's floor) "
                             f"between dt and dt/4, {len(self.marks)} of the values; the "
                             "change is the value's uncertainty (JSON: not_converged). "
                             f"{self.reason}").rstrip()
        else:
            self.caption += (" Values at dt/4; each agrees with the run at dt (within "
                             f"{100 * CONVERGENCE_RTOL:g} % or its unit's floor).")

    # -------------------------------------------------------- reading by column name
    def index(self, column: str) -> int:
        """The position of ``column``; a clear error naming the columns otherwise."""
        try:
            return self.columns.index(column)
        except ValueError:
            raise ScaraPinError(f"table {self.name} has no column {column!r}: it has "
                                f"{', '.join(self.columns)}") from None

    def unit(self, column: str) -> str | None:
        """The unit of ``column`` (None for a label)."""
        return (self.units or [None] * len(self.columns))[self.index(column)]

    def records(self, *, fine: bool = False, **where) -> list[dict[str, Any]]:
        """The rows as {column: value} whose columns equal ``where`` (a column whose name
        is no identifier: ``**{"control rate [Hz]": 1000.0}``); ``fine``: the dt/4 rows
        (which a checked table quotes anyway)."""
        rows = self.fine if fine else self.rows
        if rows is None:
            raise ScaraPinError(f"table {self.name} has no dt/4 rows")
        keys = {self.index(k): v for k, v in where.items()}
        return [dict(zip(self.columns, row, strict=True)) for row in rows
                if all(row[j] == v for j, v in keys.items())]

    def value(self, column: str, *, fine: bool = False, **where) -> Any:
        """The one value of ``column`` in the row that ``where`` picks (see :meth:`records`)."""
        j = self.index(column)
        rows = self.fine if fine else self.rows
        if rows is None:
            raise ScaraPinError(f"table {self.name} has no dt/4 rows")
        return rows[self._row(rows, where)][j]

    def _row(self, rows: list[list[Any]], where: dict) -> int:
        """The index of the one row of ``rows`` whose columns equal ``where``."""
        keys = {self.index(k): v for k, v in where.items()}
        found = [i for i, row in enumerate(rows) if all(row[j] == v for j, v in keys.items())]
        if len(found) != 1:
            raise ScaraPinError(f"table {self.name}: {len(found)} rows match {where}, "
                                "expected 1")
        return found[0]

    def column(self, column: str, *, fine: bool = False, **where) -> list[Any]:
        """The values of ``column`` in the rows that ``where`` picks, in table order."""
        return [r[self.columns[self.index(column)]]
                for r in self.records(fine=fine, **where)]

    def uncertainty(self, column: str, **where) -> float:
        """``|x(dt) - x(dt/4)|`` of ``column`` in the one row ``where`` picks (0 for a table
        without a dt/4 check, or a cell that is not a number)."""
        j = self.index(column)
        if self.coarse is None:
            return 0.0
        i = self._row(self.rows, where)
        v, w = self.coarse[i][j], self.rows[i][j]
        numbers = all(isinstance(x, (int, float, np.number)) and not isinstance(x, bool)
                      for x in (v, w))
        return abs(float(v) - float(w)) if numbers else 0.0

    def largest_changes(self) -> dict[str, float]:
        """Per column with marks, the largest relative change between dt and dt/4."""
        out: dict[str, float] = {}
        for _, j, v, w in self.marks:
            c = self.columns[j]
            out[c] = max(out.get(c, 0.0), abs(v - w) / abs(w))
        return out

    @property
    def marked(self) -> set[tuple[int, int]]:
        return {(i, j) for i, j, _, _ in self.marks}

    def cell(self, v: Any, mark: bool = False) -> str:
        if isinstance(v, (float, np.floating)):
            return self.fmt.format(float(v)) + (f" {MARK}" if mark else "")
        return "" if v is None else str(v)

    def _cells(self):
        marked = self.marked
        for i, row in enumerate(self.rows):
            yield [(self.cell(v, (i, j) in marked), isinstance(v, (int, float, np.number))
                    and not isinstance(v, bool)) for j, v in enumerate(row)]

    def markdown(self) -> str:
        def esc(text: str) -> str:
            return text.replace("|", "\\|")

        head = "| " + " | ".join(esc(c) for c in self.columns) + " |"
        numeric = [all(isinstance(r[j], (int, float, np.number)) for r in self.rows)
                   for j in range(len(self.columns))] if self.rows else []
        sep = "|" + "|".join("---:" if n else ":---" for n in numeric) + "|" if numeric \
            else "|" + "|".join("---" for _ in self.columns) + "|"
        body = ["| " + " | ".join(esc(c) for c, _ in row) + " |" for row in self._cells()]
        cap = f"\n\n*Table {self.name}: {self.caption}*" if self.caption else ""
        return "\n".join([head, sep, *body]) + cap

    def html(self) -> str:
        head = "".join(f"<th>{html.escape(c)}</th>" for c in self.columns)
        body = "".join(
            "<tr>" + "".join(f'<td class="{"num" if num else "txt"}">{html.escape(c)}</td>'
                             for c, num in row) + "</tr>" for row in self._cells())
        cap = f"<caption>Table {html.escape(self.name)}: {html.escape(self.caption)}</caption>" \
            if self.caption else ""
        table = f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
        if len(self.rows) <= COLLAPSE_ROWS:
            return table
        return (f'<details class="long-table"><summary>Table {html.escape(self.name)}: '
                f"{len(self.rows)} rows (click to open; whole in tables/"
                f"{html.escape(self.name)}.csv and .json)</summary>{table}</details>")

    def _repr_html_(self) -> str:  # a notebook shows the table
        return self.html()

    def to_pandas(self, *, fine: bool = True):
        """The table as a pandas DataFrame, each column named with its unit ("RMS task
        error [m]" stays, "payload" becomes "payload [kg]"); ``fine``: the dt/4 rows (the
        ones a checked table quotes), else the rows at the step."""
        return data_frame(self.columns, self.rows if fine or self.coarse is None
                          else self.coarse, self.units)

    def save(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)

        def plain(v):
            if isinstance(v, (float, np.floating)):
                v = float(v)
                return v if np.isfinite(v) else None  # JSON holds no NaN or Infinity
            return v

        with open(folder / f"{self.name}.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            units = self.units or [None] * len(self.columns)
            w.writerow([f"{c} [{u}]" if u and "[" not in c else c  # e.g. "e2 [m]"
                        for c, u in zip(self.columns, units, strict=True)])
            for row in self.rows:
                w.writerow(["" if plain(v) is None else plain(v) for v in row])
        records = [{c: plain(v) for c, v in zip(self.columns, row, strict=True)}
                   for row in self.rows]
        doc = {"name": self.name, "caption": self.caption, "columns": self.columns,
               "units": dict(zip(self.columns, self.units, strict=True)) if self.units else None,
               "rows": records}
        if self.fine is not None:
            doc["quoted"] = "dt/4"
            doc["not_converged"] = [{"row": i, "column": self.columns[j], "at_dt": v,
                                     "at_dt_over_4": w, "uncertainty": abs(v - w)}
                                    for i, j, v, w in self.marks]
        (folder / f"{self.name}.json").write_text(json.dumps(doc, indent=1, allow_nan=False))


@dataclass
class Figure:
    path: str  #: relative to the report folder
    caption: str


def data_frame(columns, rows, units=None):
    """A pandas DataFrame of ``rows`` under ``columns``, a unit in each column's name where
    it is not there already; one line naming pandas where it is not installed."""
    try:
        import pandas
    except ImportError:
        raise ScaraPinError("to_pandas needs pandas: pip install pandas (or "
                            "'scara-pin[notebook]')") from None
    units = list(units or [None] * len(columns))
    names = [c if u is None or f"[{u}]" in c else f"{c} [{u}]"
             for c, u in zip(columns, units, strict=True)]
    return pandas.DataFrame([list(r) for r in rows], columns=names)


@dataclass
class Text:
    body: str  #: plain text; paragraphs separated by blank lines; `code` kept


@dataclass
class Link:
    path: str
    label: str


@dataclass
class Section:
    key: str
    title: str
    blocks: list = field(default_factory=list)
    subsections: list[Section] = field(default_factory=list)

    def add(self, block) -> Any:
        self.blocks.append(block)
        return block


