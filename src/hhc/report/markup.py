"""Building blocks of the report page: numbers, table cells with their JSON key and exact
value, tables, embedded figures, paragraphs and the inline style sheet."""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["_CSS", "_Cell", "fmt", "_figure", "_p", "_table"]

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0; color: #1b1f24;
       background: #fafafa; line-height: 1.45; }
main { max-width: 1100px; margin: 0 auto; padding: 1.5rem 1.25rem 4rem; background: #fff; }
h1 { font-size: 1.7rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.3rem; border-bottom: 1px solid #d0d7de; padding-bottom: 0.2rem; margin-top: 2.2rem; }
h3 { font-size: 1.05rem; margin-top: 1.4rem; }
p.lead { color: #57606a; margin-top: 0; }
nav ol { columns: 2; padding-left: 1.2rem; }
.table-wrap { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; margin: 0.6rem 0 1rem; font-size: 0.86rem; }
th, td { border: 1px solid #d0d7de; padding: 0.25rem 0.5rem; vertical-align: top; }
th { background: #f3f4f6; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.text { overflow-wrap: anywhere; }
figure { margin: 1rem 0 1.6rem; }
figure img { max-width: min(100%, 900px); height: auto; display: block; border: 1px solid #eaeef2; }
td:first-child, #machine-table td:nth-child(3) { white-space: nowrap; }
figcaption { font-size: 0.85rem; color: #57606a; margin-top: 0.3rem; }
.binding { background: #fff8c5; border-left: 4px solid #d4a72c; padding: 0.6rem 0.9rem; }
.bad { color: #cf222e; font-weight: 600; }
code { font-size: 0.85em; background: #f3f4f6; padding: 0 0.2em; }
"""


def fmt(value: Any, spec: str = ".3f", scale: float = 1.0) -> str:
    """How a number is shown: ``-`` for None/NaN, ``inf``, else ``format(scale * value, spec)``."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)) and math.isinf(value):
        return "inf"
    if isinstance(value, (int, float)):
        return format(value if scale == 1.0 else scale * value, spec)
    return str(value)


class _Cell:
    """A table cell: text, or a number with its JSON key, exact value and format."""

    def __init__(
        self,
        value: Any,
        key: str | None = None,
        spec: str = ".3f",
        scale: float = 1.0,
        text: str | None = None,
        css: str | None = None,
    ):
        self.value, self.key, self.spec, self.scale = value, key, spec, scale
        self.text, self.css = text, css

    def render(self) -> str:
        numeric = isinstance(self.value, (int, float)) and not isinstance(self.value, bool)
        shown = self.text if self.text is not None else fmt(self.value, self.spec, self.scale)
        attrs = []
        if self.key is not None:
            attrs.append(f'data-key="{html.escape(self.key)}"')
            attrs.append(f'data-value="{html.escape(_exact(self.value))}"')
        css = self.css or ("num" if numeric or self.value is None else "text")
        attrs.append(f'class="{css}"')
        return f"<td {' '.join(attrs)}>{html.escape(shown)}</td>"


def _exact(value: Any) -> str:
    """The value as JSON writes it (``repr`` of a float round-trips)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _table(table_id: str, heads: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in heads)
    body = []
    for row in rows:
        name = row[0]
        cells = [c if isinstance(c, _Cell) else _Cell(c) for c in row]
        body.append(
            f'<tr data-row="{html.escape(str(getattr(name, "value", name)))}">'
            + "".join(c.render() for c in cells)
            + "</tr>"
        )
    return (
        f'<div class="table-wrap"><table id="{html.escape(table_id)}"><thead><tr>{head}</tr></thead>'
        f"<tbody>{''.join(body)}</tbody></table></div>"
    )


def _figure(path: Path, caption: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (
        f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(caption)}" '
        f'data-file="{html.escape(path.name)}"><figcaption>{html.escape(caption)}</figcaption></figure>'
    )


def _p(text: str) -> str:
    return f"<p>{html.escape(text)}</p>"
