"""Markdown tables for every report (benchmark, sweeps, paper metrics): one writer."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

__all__ = ["fmt", "markdown_table"]


def fmt(value, digits: int = 4) -> str:
    """A table cell: ``n/a`` for None, ``true``/``false`` for bools, ``digits`` significant digits for numbers."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float)):
        return f"{value:.{digits}g}"
    return str(value)


def markdown_table(header: Sequence[str], rows: Iterable[Sequence]) -> str:
    """A GitHub-flavoured markdown table; cells that are not strings go through :func:`fmt`."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = [c if isinstance(c, str) else fmt(c) for c in row]
        if len(cells) != len(header):
            raise ValueError(f"markdown_table: a row has {len(cells)} cells for {len(header)} columns")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
