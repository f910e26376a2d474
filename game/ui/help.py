"""The help overlay's text and the README's Controls table, both made from
the binding table (:mod:`game.ui.bindings`), so they list exactly the keys
the code reads.

``HELP``: one ``(keys, what they do)`` pair per row of the table, in its
order (the renderer lays them out in two columns).  :func:`controls_table`:
the markdown table of the README's Controls section (``scripts/controls_table.py``
prints it and writes it into README.md).
"""
from __future__ import annotations

from game.ui import bindings

HELP: list[tuple[str, str]] = [(row.label, row.help) for row in bindings.rows()]


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def controls_table() -> str:
    """The README's Controls table: ``| keys | what they do |``, one line per
    row of the binding table (its longer README texts), no trailing newline."""
    lines = ["| keys | what they do |", "|---|---|"]
    lines += [f"| {_cell(row.label)} | {_cell(row.doc)} |" for row in bindings.rows()]
    return "\n".join(lines)
