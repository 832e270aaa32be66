"""Tables on standard output: a rich table on a terminal, plain text in a pipe, or JSON.

A listing is a list of records (dicts with the same keys).  :func:`emit` writes it

* as JSON (a list of objects) with ``--json``;
* as a box-drawn :mod:`rich` table when standard output is a terminal;
* otherwise as plain text, one record per line, the fields separated by a tab and no
  header line, so that ``armlab scenarios | cut -f1`` prints the names.

Tabs and newlines inside a field are replaced by spaces in the plain form, so a line is
always one record.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from typing import Any

__all__ = ["emit", "plain_lines"]


def _field(value: Any) -> str:
    return " ".join(str(value).split())


def plain_lines(records: Sequence[dict[str, Any]], columns: Sequence[str]) -> list[str]:
    """The plain-text form: one tab-separated line per record, ``columns`` in order."""
    return ["\t".join(_field(r.get(c, "")) for c in columns) for r in records]


def _is_terminal() -> bool:
    isatty = getattr(sys.stdout, "isatty", None)
    return bool(isatty and isatty())


def emit(
    records: Sequence[dict[str, Any]],
    columns: Sequence[str],
    *,
    title: str = "",
    as_json: bool = False,
    justify_right: Sequence[str] = (),
) -> None:
    """Write ``records`` to standard output as JSON, a rich table or plain text.

    Parameters
    ----------
    records : sequence of dict
        The rows; each has (at least) the keys ``columns``.
    columns : sequence of str
        The fields shown, in order (the JSON form keeps every key of the records).
    title : str
        Title of the rich table (terminal only).
    as_json : bool
        Write a JSON list of objects instead.
    justify_right : sequence of str
        Columns right-aligned in the rich table (numbers).
    """
    if as_json:
        sys.stdout.write(json.dumps(list(records), indent=2) + "\n")
        return
    if not _is_terminal():
        for line in plain_lines(records, columns):
            sys.stdout.write(line + "\n")
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title or None)
    for c in columns:
        table.add_column(c, justify="right" if c in justify_right else "left")
    for r in records:
        table.add_row(*(str(r.get(c, "")) for c in columns))
    Console().print(table)
