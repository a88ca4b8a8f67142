"""Reports as documents: numbered sections with text, captioned tables, interactive plots and images, written
as Markdown and as one self-contained HTML page (plotly.js inlined: nothing is fetched when it is viewed).

A :class:`Document` is built from plain data; :func:`markdown` and :func:`html_page` render it. Interactive
plots are plotly figures (zoom, hover values) in the HTML; the Markdown names them by their caption and points
to the HTML page.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

STYLE = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.7em;border-bottom:2px solid #345;padding-bottom:.3em}h2{font-size:1.3em;margin-top:2em;color:#234}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:.88em}caption{caption-side:top;text-align:left;
font-weight:600;padding:.3em 0}td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#eef2f6}td:first-child,th:first-child{text-align:left}tr:nth-child(even) td{background:#fafbfc}
figure{margin:1em 0 2em}figcaption{font-size:.9em;color:#444;margin-top:.3em}img{max-width:100%}
.meta{color:#555;font-size:.9em}.bad{color:#a00;font-weight:600}.good{color:#060}
"""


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


def markdown(doc: Document, html_name: str) -> str:
    """The document as Markdown; interactive plots are named with a pointer to ``html_name``."""
    lines = [f"# {doc.title}", "", doc.meta, ""]
    for number, section in enumerate(doc.sections, 1):
        lines += [f"## {number}. {section.title}", ""]
        for item in section.items:
            if isinstance(item, Table):
                lines += [f"**{item.caption}**", "", "| " + " | ".join(item.header) + " |",
                          "|" + " --- |" * len(item.header)]
                lines += ["| " + " | ".join(r) + " |" for r in item.rows] + [""]
            elif isinstance(item, Plot):
                lines += [f"*Interactive plot in {html_name}: {item.caption}*", ""]
            elif isinstance(item, Image):
                lines += [f"![{item.caption}]({Path(item.file).name})", "", f"*{item.caption}*", ""]
            else:
                lines += [str(item), ""]
    return "\n".join(lines) + "\n"


def html_page(doc: Document) -> str:
    """The document as one self-contained HTML page (plotly.js inlined once, PNGs as data URIs)."""
    import plotly.io as pio
    from plotly.offline import get_plotlyjs

    e = html.escape
    parts = [f"<h1>{e(doc.title)}</h1>", f"<p class='meta'>{e(doc.meta)}</p>"]
    plots = 0
    for number, section in enumerate(doc.sections, 1):
        parts.append(f"<h2 id='s{number}'>{number}. {e(section.title)}</h2>")
        for item in section.items:
            if isinstance(item, Table):
                parts.append(f"<table><caption>{e(item.caption)}</caption><tr>"
                             + "".join(f"<th>{e(h)}</th>" for h in item.header) + "</tr>"
                             + "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in item.rows)
                             + "</table>")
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
