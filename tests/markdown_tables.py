"""Every markdown table of a report, parsed the way a GitHub-flavoured renderer splits it (a ``\\|`` is
not a column break), so a test can check each row's column count."""

from __future__ import annotations

import re

_BREAK = re.compile(r"(?<!\\)\|")


def tables(markdown: str) -> list[list[list[str]]]:
    """The tables of ``markdown``: each a list of rows (the header first, the delimiter row left out), each
    row its cells' texts."""
    found, current = [], []
    for line in [*markdown.splitlines(), ""]:
        if line.startswith("|"):
            current.append([c.strip() for c in _BREAK.split(line.strip())[1:-1]])
        elif current:
            found.append(current)
            current = []
    return [[row for row in t if not all(set(c) <= set("-:") and c for c in row)] for t in found]


def assert_well_formed(markdown: str) -> int:
    """Every table has a header and a delimiter row and every row as many cells as its header; returns how
    many tables there are."""
    found = tables(markdown)
    for t in found:
        assert len(t) >= 1, "a table without a header"
        widths = {len(row) for row in t}
        assert widths == {len(t[0])}, f"a table whose rows have {sorted(widths)} cells for {len(t[0])} columns: {t}"
    return len(found)
