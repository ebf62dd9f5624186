"""The report as Markdown and as one self-contained HTML page (figures embedded)."""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from pathlib import Path

from ..core.document import Figure, Link, Section, Table, Text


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
           findings: Sequence[str] = (), answers: Sequence[str] = ()) -> None:
    """Write ``report.md`` and ``report.html`` for ``sections`` into ``root``."""
    md = [f"# {title}", "", preamble, ""]
    if answers:
        md += ["## Answers", ""] + [f"{k}. {a}" for k, a in enumerate(answers, 1)] + [""]
    if findings:
        md += ["## Key findings", ""] + [f"- {f}" for f in findings] + [""]
    for s in sections:
        md += _md_blocks(s, 2)
    (root / "report.md").write_text("\n".join(md))
    nav = "".join(f"<a href='#{s.key}'>{html.escape(s.title)}</a>" for s in sections)
    body = [f"<h1>{html.escape(title)}</h1>", f"<p>{_inline(preamble)}</p>", f"<nav>{nav}</nav>"]
    if answers:
        items = "".join(f"<li>{_inline(a)}</li>" for a in answers)
        body.append(f"<h2 id='answers'>Answers</h2><ol class='answers'>{items}</ol>")
    if findings:
        items = "".join(f"<li>{_inline(f)}</li>" for f in findings)
        body.append(f"<h2 id='findings'>Key findings</h2><ul>{items}</ul>")
    for s in sections:
        body += _html_blocks(s, 2, root)
    (root / "report.html").write_text(
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{_CSS}</style></head><body>{''.join(body)}</body></html>")
