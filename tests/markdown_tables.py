"""The rows of the markdown tables the project renders (BENCHMARKS.md, RESULTS.md, the report),
read back for the tests that check them; one reader, so the tests agree on what a cell is."""

from __future__ import annotations

import re

_RULE = re.compile(r"^\|[\s:|-]+\|$")  # a header's rule: only pipes, dashes, colons and spaces


def table_rows(markdown: str) -> list[list[str]]:
    """The stripped cells of every table line of `markdown` (headers included, rules left out),
    in order. A cell holds no `|` of its own: the renderers write none into a cell."""
    return [
        [cell.strip() for cell in line.strip().strip("|").split("|")]
        for line in markdown.splitlines()
        if line.strip().startswith("|") and not _RULE.match(line.strip())
    ]


def table_dicts(markdown: str) -> list[dict[str, str]]:
    """The rows below the first table line of `markdown` (its header), keyed by the header's cells."""
    header, *rows = table_rows(markdown)
    return [dict(zip(header, row, strict=True)) for row in rows]
