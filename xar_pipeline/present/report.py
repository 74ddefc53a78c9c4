"""``report.html``: one self-contained page a person opens, with every image embedded.

A report is a title and a list of sections; a section is a heading and blocks of HTML built
by the helpers below (:func:`paragraph`, :func:`table`, :func:`figure`, :func:`strip`,
:func:`cards`). Every
text goes through :func:`html.escape`; images are PNG files read and embedded as data URIs,
so the page can be mailed or moved without its folder.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from xar_pipeline._files import write_atomic

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 90em; color: #222; }
h1 { font-size: 1.6em; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; }
h3 { margin-bottom: .3em; }
table { border-collapse: collapse; margin: .5em 0; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { display: inline-block; margin: .3em; text-align: center; vertical-align: top; }
figure img { border: 1px solid #ccc; image-rendering: pixelated; }
figcaption { font-size: .85em; color: #555; max-width: 16em; margin: auto; }
.strip { display: flex; flex-wrap: wrap; align-items: flex-start; }
table.cards { table-layout: fixed; width: 100%; border-spacing: .6em; border-collapse: separate; }
table.cards > tbody > tr > td { border: 1px solid #ddd; border-radius: 4px; width: 33%; }
table.cards h3 { font-size: 1em; margin-top: .3em; }
.note { color: #555; font-size: .9em; }
.banner { background: #fdecea; border: 2px solid #b3261e; border-radius: 4px; padding: .6em;
          font-weight: bold; }
"""


@dataclass(frozen=True)
class Section:
    """A heading and its blocks (HTML strings from the helpers of this module)."""

    title: str
    blocks: Sequence[str] = field(default_factory=tuple)
    level: int = 2


def paragraph(text: str, css_class: str | None = None) -> str:
    """A paragraph of plain text (escaped)."""
    attribute = f' class="{css_class}"' if css_class else ""
    return f"<p{attribute}>{html.escape(text)}</p>"


def table(headers: Sequence[str], rows: Sequence[Sequence[object]], digits: int = 3) -> str:
    """A table; floats are rounded to ``digits`` and right-aligned."""
    def cell(value: object) -> str:
        if isinstance(value, float):
            return f'<td class="num">{value:.{digits}f}</td>'
        if isinstance(value, int) and not isinstance(value, bool):
            return f'<td class="num">{value}</td>'
        return f"<td>{html.escape('' if value is None else str(value))}</td>"

    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = "".join("<tr>" + "".join(cell(v) for v in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def figure(png: str | Path, caption: str = "", width: int | None = None) -> str:
    """A PNG file embedded as a data URI, with a caption."""
    data = base64.b64encode(Path(png).read_bytes()).decode("ascii")
    size = f' width="{width}"' if width else ""
    text = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(caption)}"'
            f"{size}>{text}</figure>")


def strip(pngs: Sequence[tuple[str | Path, str]], width: int | None = None) -> str:
    """Figures side by side, in order: ``(path, caption)`` pairs."""
    return '<div class="strip">' + "".join(figure(p, c, width) for p, c in pngs) + "</div>"


def cards(items: Sequence[tuple[str, Sequence[str], bool]], per_row: int = 3) -> str:
    """Boxes side by side, ``per_row`` to a row: ``(title, blocks, wide)``; a wide one takes a
    whole row. A table, not CSS grid, so that every renderer lays it out the same."""
    rows, row = [], []
    for title, blocks, wide in items:
        cell = f"<h3>{html.escape(title)}</h3>{''.join(blocks)}"
        if wide:
            rows += [row] if row else []
            rows.append([f'<td colspan="{per_row}">{cell}</td>'])
            row = []
            continue
        row.append(f"<td>{cell}</td>")
        if len(row) == per_row:
            rows.append(row)
            row = []
    rows += [row] if row else []
    return ('<table class="cards"><tbody>' + "".join(f"<tr>{''.join(r)}</tr>" for r in rows)
            + "</tbody></table>")


def render(title: str, sections: Sequence[Section]) -> str:
    """The whole page as a string."""
    parts = [f"<h1>{html.escape(title)}</h1>"]
    for section in sections:
        level = min(max(section.level, 2), 4)
        parts.append(f"<h{level}>{html.escape(section.title)}</h{level}>")
        parts.extend(section.blocks)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head>"
            f"<body>{''.join(parts)}</body></html>\n")


def write_report(path: str | Path, title: str, sections: Sequence[Section]) -> Path:
    """Write ``report.html`` atomically and return its path."""
    page = render(title, sections)
    return write_atomic(Path(path), lambda tmp: Path(tmp).write_text(page, encoding="utf-8"))
