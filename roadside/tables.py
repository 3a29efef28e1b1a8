"""Tables as CSV plus Markdown: the two files every table in ``results/tables/`` is saved as."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path

from roadside.atomic import write_text_atomic


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e4 else f"{value:.0f}"
    if isinstance(value, (tuple, list)):
        return ", ".join(_cell(v) for v in value)
    return "" if value is None else str(value)


def to_markdown(rows: Sequence[dict], columns: Sequence[str] | None = None) -> str:
    """A GitHub Markdown table of ``rows`` (dicts); ``columns`` picks and orders the keys.

    >>> print(to_markdown([{"a": 1, "b": 0.5}]))
    | a | b |
    |---|---|
    | 1 | 0.5 |
    """
    columns = list(columns or (rows[0].keys() if rows else []))
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(_cell(row.get(c)).replace("|", "\\|") for c in columns) + " |")
    return "\n".join(lines)


def to_csv(rows: Sequence[dict], columns: Sequence[str] | None = None) -> str:
    columns = list(columns or (rows[0].keys() if rows else []))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({c: _cell(row.get(c)) for c in columns})
    return buf.getvalue()


def save_table(rows: Sequence[dict], path_stem: str | Path, columns: Sequence[str] | None = None,
               title: str | None = None) -> tuple[Path, Path]:
    """Write ``<stem>.csv`` and ``<stem>.md`` (with an optional title line); returns both paths."""
    stem = Path(path_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = stem.with_suffix(".csv"), stem.with_suffix(".md")
    write_text_atomic(csv_path, to_csv(rows, columns))
    md = (f"**{title}**\n\n" if title else "") + to_markdown(rows, columns) + "\n"
    write_text_atomic(md_path, md)
    return csv_path, md_path
