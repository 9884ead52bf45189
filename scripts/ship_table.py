"""A markdown table of several `eval.ship --json` files side by side: a line per row of the shipping rule, its
target, and each file's lowest and mean cell, marked where the row passes.

    python scripts/ship_table.py shipped=shipped.json seed1=runs/seed1/ship.json
"""

import json
import sys
from pathlib import Path

from eval import ship


def cell(v: dict | None) -> str:
    """'low / mean %' of one file's row, bold where it passes; '-' where the file lacks the row."""
    if v is None:
        return "-"
    text = ship.low_mean_text(v)
    return f"**{text}**" if v["passes"] else text


def table(files: dict[str, dict]) -> str:
    """The markdown table of {column name: an eval.ship --json file's contents}, rows in the order the files give them."""
    rows = {name: {v["row"]: v for v in data["rows"]} for name, data in files.items()}
    first: dict[str, dict] = {}  # each row's verdict in the first file that has it, for its target
    for data in files.values():
        for v in data["rows"]:
            first.setdefault(v["row"], v)
    head = ["row", "target"] + [f"{n} ({files[n]['episodes']} eps): low / mean" for n in files]
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join(["---"] * 2 + ["---:"] * len(files)) + " |"]
    for r in first:
        lines.append("| " + " | ".join([r, ship.target_text(first[r])] + [cell(rows[n].get(r)) for n in files]) + " |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    if not argv or any("=" not in a for a in argv):
        print("usage: python scripts/ship_table.py NAME=SHIP_JSON [NAME=SHIP_JSON ...]", file=sys.stderr)
        return 2
    pairs = [a.split("=", 1) for a in argv]  # [NAME, SHIP_JSON]
    names = [name for name, _ in pairs]
    if len(set(names)) < len(names):
        print(f"ship_table: each NAME once, got {', '.join(names)}", file=sys.stderr)
        return 2
    try:
        files = {name: json.loads(Path(path).read_text()) for name, path in pairs}
        print(table(files))
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"ship_table: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
