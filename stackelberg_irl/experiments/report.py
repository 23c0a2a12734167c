"""Markdown tables for every report (benchmark, sweeps, paper metrics): one writer, one number format."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

__all__ = ["fmt", "markdown_table"]


def fmt(value, digits: int = 4, grouping: bool = True) -> str:
    """A number as every report writes it: ``digits`` significant digits in fixed point (no float noise:
    ``56.76``, not ``56.760000000000005``; trailing zeros dropped), the integer part in full from 10^digits up
    with thousands separated (``10,190``, never ``1.019e+04``), scientific only below 10^-4 (``2.345e-05``);
    ints in full (``600,000``); ``n/a`` for None, ``true``/``false`` for bools. Anything else as ``str``.
    ``grouping=False``: no thousands separators (a plain-text table a script may parse)."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return str(value).lower()
    sep = "," if grouping else ""
    if isinstance(value, int):
        return f"{value:{sep}}"
    if not isinstance(value, float):
        return str(value)
    if not math.isfinite(value):
        return str(value)
    magnitude = abs(value)
    if magnitude == 0.0:
        return "0"
    if magnitude < 1e-4:
        return f"{value:.{digits - 1}e}"
    exponent = math.floor(math.log10(magnitude))
    decimals = max(0, digits - 1 - exponent)
    text = f"{value:{sep}.{decimals}f}"
    if decimals and float(text.replace(",", "")) != 0.0:  # 1.500 -> 1.5; 2.000 -> 2
        text = text.rstrip("0").rstrip(".")
    return text


def _cell(text: str) -> str:
    """A cell's text with its pipes escaped (a ``|`` would split the cell) and no line break."""
    return " ".join(text.replace("|", "\\|").split())


def markdown_table(header: Sequence[str], rows: Iterable[Sequence]) -> str:
    """A GitHub-flavoured markdown table; cells that are not strings go through :func:`fmt`, and a ``|`` in a
    cell is escaped."""
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = [_cell(c if isinstance(c, str) else fmt(c)) for c in row]
        if len(cells) != len(header):
            raise ValueError(f"markdown_table: a row has {len(cells)} cells for {len(header)} columns")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
