"""The report page of a result directory: ``report.md`` and ``report.html``, written atomically."""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

from jumpctl.io.atomic import atomic_write_text

__all__ = ["write_pages", "Table"]

#: A table of a report page: (heading, column headers, rows of cells).
Table = tuple[str, Sequence[str], Sequence[Sequence[str]]]


def write_pages(
    d: Path,
    title: str,
    rows: Sequence[tuple[str, str]],
    figures: Sequence[str],
    tables: Sequence[Table] = (),
) -> list[Path]:
    """Write ``report.md`` and ``report.html`` into ``d``.

    Args:
        d: Result directory (the PNG figures are already in it).
        title: Page title.
        rows: (quantity, formatted value) pairs of the summary table.
        figures: Names of the figures, ``<name>.png`` in ``d``.
        tables: Further tables, each (heading, header, rows); an empty heading shows none.

    Returns:
        The two paths written.
    """
    md = [f"# {title}", "", "| quantity | value |", "|---|---|"]
    md += [f"| `{k}` | {val} |" for k, val in rows]
    page = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>",
        "<style>body{font-family:sans-serif;max-width:900px;margin:auto}"
        f"td,th{{padding:2px 8px}}</style></head><body><h1>{html.escape(title)}</h1><table>",
    ]
    page += [
        f"<tr><td><code>{html.escape(k)}</code></td><td>{html.escape(val)}</td></tr>"
        for k, val in rows
    ]
    page += ["</table>"]
    for heading, head, body in tables:
        if heading:
            md += ["", f"## {heading}"]
            page += [f"<h2>{html.escape(heading)}</h2>"]
        md += ["", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        md += ["| " + " | ".join(r) + " |" for r in body]
        page += ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"]
        page += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in body]
        page += ["</table>"]
    md += [""] + [f"![{f}]({f}.png)" for f in figures] + [""]
    page += [f"<p><img src='{f}.png' alt='{f}' width='800'></p>" for f in figures]
    page += ["</body></html>"]
    atomic_write_text(d / "report.md", "\n".join(md))
    atomic_write_text(d / "report.html", "\n".join(page) + "\n")
    return [d / "report.md", d / "report.html"]
