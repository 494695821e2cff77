"""The report as a list of blocks, rendered twice: Markdown (images by relative path) and one
self-contained HTML page (images as base64 data URIs, CSS inline), so both say the same thing."""

from __future__ import annotations

import base64
import html
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Bullets", "Cell", "Heading", "Image", "Para", "Table", "render_html", "render_markdown"]


@dataclass
class Cell:
    text: str
    bold: bool = False


@dataclass
class Heading:
    level: int
    text: str


@dataclass
class Para:
    text: str  # `backticks` become code in both renderings


@dataclass
class Bullets:
    items: list[str]


@dataclass
class Table:
    header: list[str]
    rows: list[list[Cell | str]]
    caption: str | None = None
    align: str | None = None  # one letter per column, "l" or "r"; default: the first left, the rest right


@dataclass
class Image:
    path: Path
    alt: str
    caption: str | None = None
    extra: dict = field(default_factory=dict)


def _align(t: Table) -> str:
    return t.align or "l" + "r" * (len(t.header) - 1)


def _cell(c) -> Cell:
    return c if isinstance(c, Cell) else Cell(str(c))


# -- Markdown ------------------------------------------------------------------------------------
def _md_cell(c: Cell) -> str:
    t = c.text.replace("|", "\\|")
    return f"**{t}**" if c.bold and t else t


def render_markdown(blocks, out_dir: Path) -> str:
    lines: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            lines += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Para):
            lines += [b.text, ""]
        elif isinstance(b, Bullets):
            lines += [f"- {i}" for i in b.items] + [""]
        elif isinstance(b, Table):
            if b.caption:
                lines += [b.caption, ""]
            lines.append("| " + " | ".join(_md_cell(Cell(h)) for h in b.header) + " |")
            lines.append("|" + "|".join(" --- " if a == "l" else " ---: " for a in _align(b)) + "|")
            lines += ["| " + " | ".join(_md_cell(_cell(c)) for c in row) + " |" for row in b.rows]
            lines.append("")
        elif isinstance(b, Image):
            rel = Path(os.path.relpath(b.path, out_dir)).as_posix()
            lines += [f"![{b.alt}]({rel})", ""]
            if b.caption:
                lines += [f"*{b.caption}*", ""]
        else:
            raise TypeError(f"unknown block {b!r}")
    return "\n".join(lines).rstrip() + "\n"


# -- HTML ----------------------------------------------------------------------------------------
CSS = """
body { font-family: -apple-system, "Segoe UI", Roboto, "Noto Sans", "Noto Sans CJK SC", "WenQuanYi Micro Hei", sans-serif;
       max-width: 1150px; margin: 1.5em auto; padding: 0 1em; color: #222; line-height: 1.4; }
h1 { border-bottom: 2px solid #444; padding-bottom: .2em; }
h2 { border-bottom: 1px solid #bbb; margin-top: 1.8em; }
table { border-collapse: collapse; margin: .4em 0 1.2em; font-size: 14px; }
th, td { border: 1px solid #ccc; padding: 3px 9px; }
th { background: #f0f0f0; }
td { font-variant-numeric: tabular-nums; white-space: nowrap; }
td.r { text-align: right; }
td.l { text-align: left; }
tr:nth-child(even) td { background: #fafafa; }
.caption { font-size: 14px; color: #444; margin: .2em 0; }
figure { margin: .6em 0 1.4em; }
figcaption { font-size: 13px; color: #555; font-style: italic; }
img { max-width: 100%; image-rendering: pixelated; border: 1px solid #ddd; }
code { background: #f3f3f3; padding: 0 3px; border-radius: 3px; }
"""


def _inline(text: str) -> str:
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text))


def _data_uri(path: Path) -> str:
    kind = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}.get(
        path.suffix.lower(), "application/octet-stream"
    )
    return f"data:{kind};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def render_html(blocks, title: str) -> str:
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title>",
        f"<style>{CSS}</style></head><body>",
    ]
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"<h{b.level}>{_inline(b.text)}</h{b.level}>")
        elif isinstance(b, Para):
            out.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Table):
            if b.caption:
                out.append(f'<p class="caption">{_inline(b.caption)}</p>')
            rows = ["<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in b.header) + "</tr>"]
            for row in b.rows:
                cells = []
                for c, a in zip(map(_cell, row), _align(b)):
                    t = f"<strong>{html.escape(c.text)}</strong>" if c.bold else html.escape(c.text)
                    cells.append(f'<td class="{a}">{t}</td>')
                rows.append("<tr>" + "".join(cells) + "</tr>")
            out.append("<table>" + "".join(rows) + "</table>")
        elif isinstance(b, Image):
            cap = f"<figcaption>{_inline(b.caption)}</figcaption>" if b.caption else ""
            out.append(f'<figure><img src="{_data_uri(b.path)}" alt="{html.escape(b.alt)}">{cap}</figure>')
        else:
            raise TypeError(f"unknown block {b!r}")
    out.append("</body></html>")
    return "\n".join(out) + "\n"
