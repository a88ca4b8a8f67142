"""Reports as documents: numbered sections with text, captioned tables, interactive plots and images, written
as Markdown and as one self-contained HTML page (plotly.js inlined: nothing is fetched when it is viewed).

A :class:`Document` is built from plain data; :func:`markdown` and :func:`html_page` render it. Interactive
plots are plotly figures (zoom, hover values) in the HTML; the Markdown names them by their caption and points
to the HTML page. Every report has one look: a table of contents, tables that scroll sideways inside the page
when wider than it, text columns left-aligned and numbers right-aligned, verdict cells (:class:`Verdict`)
coloured by the stylesheet's ``good`` and ``bad`` classes.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path

STYLE = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.7em;border-bottom:2px solid #345;padding-bottom:.3em}h2{font-size:1.3em;margin-top:2em;color:#234}
.scroll{overflow-x:auto;max-width:100%;margin:.5em 0 1.5em}
table{border-collapse:collapse;font-size:.88em}caption{caption-side:top;text-align:left;
font-weight:600;padding:.3em 0}td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#eef2f6}td.text,th.text{text-align:left}td:not(.text){white-space:nowrap}
tr:nth-child(even) td{background:#fafbfc}
figure{margin:1em 0 2em}figcaption{font-size:.9em;color:#444;margin-top:.3em}img{max-width:100%}
nav.toc{background:#f5f7f9;border:1px solid #dde3ea;padding:.4em 1.2em;display:inline-block}
nav.toc ol{margin:.3em 0;padding-left:1.4em}
.meta{color:#555;font-size:.9em}td.bad,.bad{color:#a00;font-weight:600}td.good,.good{color:#060;font-weight:600}
td.warn,.warn{color:#8a5a00;font-weight:600}
td.bad,tr:nth-child(even) td.bad{background:#fdf0f0}td.good,tr:nth-child(even) td.good{background:#effaf0}
td.warn,tr:nth-child(even) td.warn{background:#fff6e0}
"""
# a cell that reads as a number (a sign, digits, a decimal part, an exponent, a unit suffix such as %), or as
# no value: such columns are right-aligned, all others left-aligned
NUMERIC_CELL = re.compile(r"^\s*([-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*%?|n/a|-|inf|nan|)\s*$")


GRADES = ("good", "warn", "bad")


class Verdict(str):
    """A table cell that is a verdict: its text and its grade (``good``, ``warn`` or ``bad``; True and False
    for good and bad), which the HTML colours with the stylesheet's class of that name; in Markdown it is its
    text."""

    grade: str

    def __new__(cls, text: str, grade: bool | str):
        cell = super().__new__(cls, text)
        cell.grade = ("good" if grade else "bad") if isinstance(grade, bool) else grade
        if cell.grade not in GRADES:
            raise ValueError(f"grade = {grade!r}: must be True, False or one of {', '.join(GRADES)}")
        return cell



@dataclass
class Table:
    """A captioned table: header cells and rows of cell strings."""

    caption: str
    header: list
    rows: list


@dataclass
class Plot:
    """An interactive plot: a plotly figure (``plotly.graph_objects.Figure``) with its caption; ``plot_id`` is
    the HTML element's id."""

    caption: str
    figure: object
    plot_id: str


@dataclass
class Image:
    """A PNG figure beside the report (``file``), inlined in the HTML."""

    caption: str
    file: str


@dataclass
class Section:
    """A section: its title and its items (paragraph strings, :class:`Table`, :class:`Plot`, :class:`Image`)."""

    title: str
    items: list = field(default_factory=list)


@dataclass
class Document:
    """A report: title, a line of context (what produced it) and sections."""

    title: str
    meta: str
    sections: list = field(default_factory=list)


def anchor(number: int, title: str) -> str:
    """The anchor of section ``number`` titled ``title`` as Markdown renderers make it from its heading."""
    return re.sub(r"[^\w\- ]", "", f"{number}. {title}".lower()).replace(" ", "-")


def markdown(doc: Document, html_name: str) -> str:
    """The document as Markdown; interactive plots are named with a pointer to ``html_name``."""
    lines = [f"# {doc.title}", "", doc.meta, ""]
    lines += [f"{n}. [{s.title}](#{anchor(n, s.title)})" for n, s in enumerate(doc.sections, 1)] + [""]
    for number, section in enumerate(doc.sections, 1):
        lines += [f"## {number}. {section.title}", ""]
        for item in section.items:
            if isinstance(item, Table):
                lines += [f"**{item.caption}**", "", "| " + " | ".join(item.header) + " |",
                          "|" + "".join(" --- |" if text else " ---: |" for text in text_columns(item))]
                lines += ["| " + " | ".join(r) + " |" for r in item.rows] + [""]
            elif isinstance(item, Plot):
                lines += [f"*Interactive plot in {html_name}: {item.caption}*", ""]
            elif isinstance(item, Image):
                lines += [f"![{item.caption}]({Path(item.file).name})", "", f"*{item.caption}*", ""]
            else:
                lines += [str(item), ""]
    return "\n".join(lines) + "\n"


def text_columns(table: Table) -> list[bool]:
    """Per column: whether it holds text (left-aligned) rather than numbers (right-aligned)."""
    return [any(not NUMERIC_CELL.match(str(r[j])) for r in table.rows if j < len(r)) or not table.rows
            for j in range(len(table.header))]


def _cell(tag: str, text, text_column: bool) -> str:
    classes = [c for c in ("text" if text_column else None, getattr(text, "grade", None)) if c]
    return f"<{tag}{' class=' + repr(' '.join(classes)) if classes else ''}>{html.escape(str(text))}</{tag}>"


def html_table(table: Table) -> str:
    """A table inside a box that scrolls sideways when the table is wider than the page."""
    text = text_columns(table)
    head = "".join(_cell("th", h, t) for h, t in zip(table.header, text, strict=True))
    body = "".join("<tr>" + "".join(_cell("td", c, t) for c, t in zip(r, text, strict=False)) + "</tr>"
                   for r in table.rows)
    caption = f"<caption>{html.escape(table.caption)}</caption>"
    return f"<div class='scroll'><table>{caption}<tr>{head}</tr>{body}</table></div>"


def html_page(doc: Document) -> str:
    """The document as one self-contained HTML page (plotly.js inlined once, PNGs as data URIs), with a
    table of contents."""
    import plotly.io as pio
    from plotly.offline import get_plotlyjs

    e = html.escape
    toc = "".join(f"<li><a href='#s{n}'>{e(s.title)}</a></li>" for n, s in enumerate(doc.sections, 1))
    parts = [f"<h1>{e(doc.title)}</h1>", f"<p class='meta'>{e(doc.meta)}</p>",
             f"<nav class='toc'><strong>Contents</strong><ol>{toc}</ol></nav>"]
    plots = 0
    for number, section in enumerate(doc.sections, 1):
        parts.append(f"<h2 id='s{number}'>{number}. {e(section.title)}</h2>")
        for item in section.items:
            if isinstance(item, Table):
                parts.append(html_table(item))
            elif isinstance(item, Plot):
                plots += 1
                div = pio.to_html(item.figure, include_plotlyjs=False, full_html=False, div_id=item.plot_id,
                                  config={"responsive": True, "displaylogo": False})
                parts.append(f"<figure class='plot'>{div}<figcaption>{e(item.caption)}</figcaption></figure>")
            elif isinstance(item, Image):
                data = base64.b64encode(Path(item.file).read_bytes()).decode()
                parts.append(f"<figure><img alt='{e(item.caption)}' src='data:image/png;base64,{data}'>"
                             f"<figcaption>{e(item.caption)}</figcaption></figure>")
            else:
                parts.append(f"<p>{e(str(item))}</p>")
    script = f"<script>{get_plotlyjs()}</script>" if plots else ""
    return (f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{e(doc.title)}</title>"
            f"<style>{STYLE}</style>{script}</head><body>{''.join(parts)}</body></html>")
