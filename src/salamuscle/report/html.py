"""Self-contained HTML pages: tables, and figures embedded as data URIs, so that one file
can be mailed, archived or opened from a CD, as the thesis' appendix was."""

from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass, field
from pathlib import Path

MIME = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml"}

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px;
       color: #222; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; }
table { border-collapse: collapse; margin: 1em 0; font-size: .9em; }
caption { text-align: left; font-weight: 600; padding-bottom: .3em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
thead th { background: #f3f3f3; }
figure { margin: 1.5em 0; } figure img, figure video { max-width: 100%; }
figcaption { font-size: .9em; color: #555; }
p.note { font-size: .9em; color: #555; }
"""


@dataclass(frozen=True)
class Table:
    """A caption, a header row and rows of cells (numbers are formatted, None shows -)."""

    caption: str
    header: list[str]
    rows: list[list]


@dataclass(frozen=True)
class Figure:
    """An image file to embed, with a caption."""

    path: Path
    caption: str


@dataclass(frozen=True)
class Section:
    heading: str
    notes: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    links: list[tuple[str, str]] = field(default_factory=list)  # (text, href)


def cell(value) -> str:
    """One table cell: floats with 4 significant digits, NaN and None as a dash."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return html.escape(str(value))


def _table(table: Table) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in table.header)
    body = "".join(
        "<tr>" + "".join(f"<td>{cell(v)}</td>" for v in row) + "</tr>" for row in table.rows
    )
    return (
        f"<table><caption>{html.escape(table.caption)}</caption>"
        f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    )


def data_uri(path: Path) -> str:
    """The file at ``path`` as a base64 data URI."""
    mime = MIME.get(path.suffix.lower())
    if mime is None:
        raise ValueError(f"cannot embed {path.name}: only {', '.join(MIME)} files.")
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _figure(figure: Figure) -> str:
    alt = html.escape(figure.caption)
    return (
        f'<figure><img src="{data_uri(figure.path)}" alt="{alt}">'
        f"<figcaption>{alt}</figcaption></figure>"
    )


def page(title: str, sections: list[Section], subtitle: str = "") -> str:
    """The whole HTML document."""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if subtitle:
        parts.append(f'<p class="note">{html.escape(subtitle)}</p>')
    for section in sections:
        parts.append(f"<section><h2>{html.escape(section.heading)}</h2>")
        parts += [f'<p class="note">{html.escape(n)}</p>' for n in section.notes]
        if section.links:
            items = "".join(
                f'<li><a href="{html.escape(href)}">{html.escape(text)}</a></li>'
                for text, href in section.links
            )
            parts.append(f"<ul>{items}</ul>")
        parts += [_table(t) for t in section.tables]
        parts += [_figure(f) for f in section.figures]
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write_page(path: Path, title: str, sections: list[Section], subtitle: str = "") -> Path:
    """Write `page` to ``path`` (UTF-8)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page(title, sections, subtitle), encoding="utf-8")
    return path
