"""Print the README's Controls table, made from the key-binding table
(game/ui/bindings.py through game.ui.help.controls_table).

    .venv/bin/python scripts/controls_table.py            # print it
    .venv/bin/python scripts/controls_table.py --write    # replace the table in README.md

``--write`` replaces the first markdown table under "## Controls" (the
prose around it stays); tests/ui/test_help.py checks that README.md holds
exactly this table.
"""
from __future__ import annotations

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from game.ui.help import controls_table  # noqa: E402  (after the path)

README = os.path.join(ROOT, "README.md")
SECTION = "## Controls"


def table_span(lines: list[str]) -> tuple[int, int]:
    """(first, end) line indices of the first table in the Controls section."""
    start = lines.index(SECTION)
    first = next(k for k in range(start + 1, len(lines))
                 if lines[k].startswith("|") or lines[k].startswith("## "))
    if not lines[first].startswith("|"):
        raise ValueError(f"no table under {SECTION!r}")
    end = first
    while end < len(lines) and lines[end].startswith("|"):
        end += 1
    return first, end


def readme_table(text: str) -> str:
    """The Controls table of a README's text."""
    lines = text.split("\n")
    first, end = table_span(lines)
    return "\n".join(lines[first:end])


def with_table(text: str, table: str) -> str:
    """``text`` with its Controls table replaced by ``table``."""
    lines = text.split("\n")
    first, end = table_span(lines)
    return "\n".join(lines[:first] + table.split("\n") + lines[end:])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true", help="replace the table in README.md")
    args = parser.parse_args(argv)
    table = controls_table()
    if not args.write:
        print(table)
        return 0
    with open(README, encoding="utf-8") as f:
        text = f.read()
    updated = with_table(text, table)
    if updated != text:
        with open(README, "w", encoding="utf-8") as f:
            f.write(updated)
    print(f"{README}: Controls table {'updated' if updated != text else 'already up to date'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
