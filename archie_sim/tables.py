"""Tables as text (fixed-width columns, for a terminal: the summary, the strata, the gate's
report, ``plan``'s lines) and as HTML (for the report page).

A table is a header (column titles) and rows of already formatted cells (strings). Cells to
highlight in HTML are named by their column title, never by position.
"""

from __future__ import annotations

import html
from collections.abc import Collection, Sequence
from dataclasses import dataclass

__all__ = ["Cell", "cells_table", "fit_widths", "html_table", "text_line", "text_table"]


def fit_widths(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[int]:
    """Each column's width: its widest cell or title (in characters)."""
    return [max(len(title), *(len(row[k]) for row in rows)) if rows else len(title) for k, title in enumerate(header)]


def text_line(cells: Sequence[str], widths: Sequence[int], right: Collection[int] = (), sep: str = "  ") -> str:
    """One line of a fixed-width table: each cell padded to its column's width, flush left
    (or flush right for the column positions in `right`)."""
    return sep.join(c.rjust(w) if k in right else c.ljust(w) for k, (c, w) in enumerate(zip(cells, widths)))


def text_table(header: Sequence[str], rows: Sequence[Sequence[str]], *, free_last: bool = False) -> str:
    """The header, a rule of dashes and the rows, columns fitted to their contents and
    separated by two spaces. With `free_last`, the last column is not widened for its cells
    (a long free-text column) and lines carry no trailing spaces."""
    widths = fit_widths(header, rows)
    if free_last and widths:
        widths[-1] = len(header[-1])
    lines = [text_line(header, widths), "  ".join("-" * w for w in widths)]
    lines += [text_line(row, widths) for row in rows]
    if free_last:
        lines = [line.rstrip() for line in lines]
    return "\n".join(lines)


def html_table(header: Sequence[str], rows: Sequence[Sequence[str]], bad: Sequence[Collection[str]] = ()) -> str:
    """A ``<table>`` with a header row; ``bad[k]`` holds the titles of the columns whose cell
    in row k is marked ``class='bad'``. Every text is escaped."""
    esc = html.escape
    parts = ["<table><tr>" + "".join(f"<th>{esc(title)}</th>" for title in header) + "</tr>"]
    for k, row in enumerate(rows):
        marked = bad[k] if k < len(bad) else ()
        parts.append(
            "<tr>"
            + "".join(
                f"<td class='bad'>{esc(cell)}</td>" if title in marked else f"<td>{esc(cell)}</td>"
                for title, cell in zip(header, row)
            )
            + "</tr>"
        )
    parts.append("</table>")
    return "\n".join(parts)


@dataclass(frozen=True)
class Cell:
    """One cell of `cells_table`: its displayed `text`, an optional link (`href`, relative), the
    value it sorts by (`sort`: a number as text, ``Infinity`` allowed; None: sorted by its text)
    and whether it is marked ``class='bad'``."""

    text: str
    href: str | None = None
    sort: str | None = None
    bad: bool = False

    def html(self) -> str:
        esc = html.escape
        attrs = (" class='bad'" if self.bad else "") + (f" data-v='{esc(self.sort)}'" if self.sort is not None else "")
        text = f"<a href='{esc(self.href)}'>{esc(self.text)}</a>" if self.href else esc(self.text)
        return f"<td{attrs}>{text}</td>"


def cells_table(
    header: Sequence[str],
    rows: Sequence[Sequence[Cell | str]],
    *,
    table_id: str | None = None,
    keys: Sequence[str] | None = None,
    numeric: Collection[str] = (),
) -> str:
    """A ``<table>`` with ``<thead>`` and ``<tbody>`` whose cells may carry links, sort values
    and marks (`Cell`; a plain string is a plain cell). `keys`: a name per column (``data-key``
    of its ``<th>``, e.g. for a script that sorts by it); `numeric`: the titles of the columns
    that sort as numbers (``data-num``). Every text is escaped."""
    esc = html.escape
    keys = list(keys) if keys is not None else [""] * len(header)
    head = ""
    for title, key in zip(header, keys):
        attrs = (f" data-key='{esc(key)}'" if key else "") + (" data-num" if title in numeric else "")
        head += f"<th{attrs}>{esc(title)}</th>"
    ident = f" id='{esc(table_id)}'" if table_id else ""
    parts = [f"<table{ident}><thead><tr>{head}</tr></thead><tbody>"]
    for row in rows:
        parts.append("<tr>" + "".join((c if isinstance(c, Cell) else Cell(c)).html() for c in row) + "</tr>")
    parts.append("</tbody></table>")
    return "\n".join(parts)
