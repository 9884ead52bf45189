"""The shipped policy's result card: every table and plot that README.md and docs/RESULTS.md cite for it, drawn from
the evaluation tools' own output files, without running an episode.

    python -m eval.report                 # rewrite the marked blocks of README.md and docs/RESULTS.md, redraw the PNGs
    python -m eval.report --check         # exit 1 (one line) if a marked block is not what it would write (CI)
    python -m eval.report --card docs/results/card --readme README.md --results docs/RESULTS.md

The card directory holds `card.json`, a manifest of figures {NAME: {title, files, source, command, run, note}},
and the files it names: `eval.ship --json` output (ship: the shipping rule, row by row), `eval.table4 --json`
output (table4), an `eval.select` file (flights), `eval.sweep`'s sweep.csv (sweep: a height sweep; long: flights
of several lengths, a file per goal read). A markdown file may hold blocks

    <!-- report:NAME -->
    ... (rewritten) ...
    <!-- /report:NAME -->

with NAME one of ship, table4, flights, sweep, long, or card (all of the card's figures with their sources);
only the blocks present in a file are rewritten, and a file with none is left alone. The PNGs (flights.png,
sweep.png, long.png) are written into the card directory with `eval.sweep.heat_map` / `eval.sweep.plot`; image
links are relative to each markdown file. A missing card, an unreadable file, or unbalanced or unknown markers:
one line and exit status 2.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import sys
from pathlib import Path

from eval import select, ship, sweep
from eval.table4 import PAPER  # the paper's Table 4
from jaxstep.cli import ArgumentParser, fail, pyplot

FIGURES = ("ship", "table4", "flights", "sweep", "long")  # the card block's order
PLOTS = {"flights": "flights.png", "sweep": "sweep.png", "long": "long.png"}
MARKER = re.compile(r"<!-- (/?)report:([A-Za-z0-9_-]+) -->")


def read_rows(path: Path) -> list[dict]:
    """`eval.sweep`'s sweep.csv as its rows: numbers as int or float, an empty field as None."""

    def value(text: str):
        if text == "":
            return None
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return text

    with open(path, newline="") as f:
        rows = [{k: value(v) for k, v in r.items()} for r in csv.DictReader(f)]
    if not rows or not {"policy", "height", "stairs", "success_rate", "falls", "episodes"} <= set(rows[0]):
        raise ValueError(f"{path}: not an eval.sweep sweep.csv")
    return rows


def load_card(card: Path) -> dict:
    """The manifest `card/card.json` with each figure's files read into "data" (a list, one entry per file:
    parsed JSON, or sweep.csv rows). ValueError names the file that is missing or unreadable."""
    if not card.is_dir():
        raise ValueError(f"--card: no directory {card}")
    try:
        manifest = json.loads((card / "card.json").read_text())
        figures = manifest["figures"]
        for name, fig in figures.items():
            if name not in FIGURES:
                raise ValueError(f"{card / 'card.json'}: unknown figure {name!r} (known: {', '.join(FIGURES)})")
            fig["data"] = [
                read_rows(card / f) if f.endswith(".csv") else json.loads((card / f).read_text()) for f in fig["files"]
            ]
    except (OSError, KeyError, TypeError, AttributeError, json.JSONDecodeError, csv.Error) as e:
        raise ValueError(f"card {card}: {type(e).__name__}: {e}") from None
    return {"dir": card, "policy": manifest.get("policy", "sac"), "figures": figures}


def pct(rate: float) -> str:
    """0.907 -> '91' (success in whole %, as the tools print it)."""
    return f"{100 * rate:.0f}"


def label(name: str, policy: str) -> str:
    """A row's policy name for a table: the shipped file, a crawl, or `NAME_hH` (goal read within H m)."""
    m = re.fullmatch(r"(.+)_h([0-9.]+)", name)
    if m:
        return f"{label(m.group(1), policy)}, goal read within {m.group(2)} m"
    return {
        "sac": f"shipped SAC (`{policy}`)",
        "baseline": "fixed crawl (`baseline`)",
        "edge-aware": "edge-aware crawl",
    }.get(name, f"`{Path(name).name}`")


def gait_text(row: dict) -> str:
    """'pitch gain 1, max 0.5 rad, stand drop 0.3' from a row's gait fields (those it has)."""
    parts = [
        f"pitch gain {row['pitch_gain']:g}" if "pitch_gain" in row else "",
        f"max {row['max_pitch']:g} rad" if "max_pitch" in row else "",
        f"stand drop {row['stand_drop']:g}" if row.get("stand_drop") else "",
    ]
    return ", ".join(p for p in parts if p)


def table4_md(rows: list[dict], policy: str) -> str:
    """Table 4's markdown: the paper's row, then a row per policy of `eval.table4 --json` rows (success per
    height, falls over all heights, mean stable steps of a success per height); the first policy in bold."""
    heights = sorted({r["height"] for r in rows})
    names = list(dict.fromkeys(r["policy"] for r in rows))
    cm = " | ".join(f"{100 * h:g} cm" for h in heights)
    lines = [
        f"| policy | {cm} | falls | mean stable steps of a success |",
        "| --- |" + " ---: |" * (len(heights) + 1) + " --- |",
        "| paper (Table 4: CoppeliaSim, SAC trained on one 10 cm stair) | "
        + " | ".join(f"{pct(PAPER[h])} %" if h in PAPER else "-" for h in heights)
        + " | - | - |",
    ]
    for i, name in enumerate(names):
        rs = {r["height"]: r for r in rows if r["policy"] == name}
        bold = "**" if i == 0 else ""
        text = label(name, policy) + (
            "" if i == 0 else f", on the policy's gait ({gait_text(next(iter(rs.values())))})"
        )
        cells = " | ".join(f"{bold}{pct(rs[h]['success_rate'])} %{bold}" if h in rs else "-" for h in heights)
        falls = sum(r["falls"] for r in rs.values())
        episodes = sum(r["episodes"] for r in rs.values())
        steps = " / ".join(
            "-" if rs.get(h, {}).get("mean_steps") is None else f"{rs[h]['mean_steps']:.1f}" for h in heights
        )
        lines.append(f"| {bold}{text}{bold} | {cells} | {falls} of {episodes} | {steps} |")
    return "\n".join(lines)


def flights_md(data: dict) -> str:
    """The best policy of an `eval.select` file as a table (a row per flight length, a column per tread, 'a / b / c %'
    over the heights) and a line: mean over the cells, per flight length, cells at >= 90 %, the worst cell."""
    row = next((r for r in data["policies"] if r["policy"] == data["best"]), None)
    if row is None:
        raise ValueError(f"the select file's best policy {data['best']!r} is not among its policies")
    grid = [c for c in row["cells"] if not c.get("extra", False)]
    heights = sorted({c["height"] for c in grid})
    treads = sorted({c["tread"] for c in grid})
    at = {(c["stairs"], c["tread"], c["height"]): c["success_rate"] for c in grid}
    hs = " / ".join(f"{100 * h:g}" for h in heights)
    lines = [
        "| stairs | " + " | ".join(f"tread {t:g} m: {hs} cm" for t in treads) + " |",
        "| --- |" + " --- |" * len(treads),
    ]
    for n in sorted({c["stairs"] for c in grid}):
        cols = [" / ".join(pct(at[n, t, h]) if (n, t, h) in at else "-" for h in heights) + " %" for t in treads]
        lines.append(f"| {n} | " + " | ".join(cols) + " |")
    w = row["worst"]
    steps = " / ".join(str(n) for n in row["by_stairs"])
    lines += [
        "",
        f"Mean **{100 * row['mean_success']:.1f} %** over the {len(grid)} cells; {steps} stairs at "
        + " / ".join(pct(v) for v in row["by_stairs"].values())
        + " %; "
        f"{sum(c['success_rate'] >= 0.9 for c in grid)} of {len(grid)} cells at >= 90 %; the weakest: "
        f"{w['stairs']} x {100 * w['height']:g} cm at tread {w['tread']:g} m, {pct(w['success_rate'])} %.",
    ]
    return "\n".join(lines)


def sweep_md(rows: list[dict], policy: str) -> str:
    """A height sweep (one flight length) as a table: a row per policy, success [%] per height, falls over all."""
    heights = sorted({r["height"] for r in rows})
    lines = [
        "| success [%] at height [cm] | " + " | ".join(f"{100 * h:g}" for h in heights) + " | falls |",
        "| --- |" + " ---: |" * (len(heights) + 1),
    ]
    for name in dict.fromkeys(r["policy"] for r in rows):
        rs = {r["height"]: r for r in rows if r["policy"] == name}
        falls, episodes = sum(r["falls"] for r in rs.values()), sum(r["episodes"] for r in rs.values())
        lines.append(
            f"| {label(name, policy)} | "
            + " | ".join(pct(rs[h]["success_rate"]) if h in rs else "-" for h in heights)
            + f" | {falls} of {episodes} |"
        )
    return "\n".join(lines)


def long_md(files: list[list[dict]], policy: str) -> str:
    """Flights of several lengths (sweep.csv rows of one or more files) as a table: a row per flight length, a
    column per policy, 'a / b / c %' over the heights."""
    rows = [r for rs in files for r in rs]
    heights = sorted({r["height"] for r in rows})
    names = list(dict.fromkeys(r["policy"] for r in rows))
    at = {(r["policy"], r["stairs"], r["height"]): r["success_rate"] for r in rows}
    hs = " / ".join(f"{100 * h:g}" for h in heights)
    head = [label(n, policy) + ("" if re.fullmatch(r".+_h[0-9.]+", n) else ", as trained") for n in names]
    lines = ["| stairs | " + " | ".join(f"{h}: {hs} cm" for h in head) + " |", "| --- |" + " --- |" * len(names)]
    for n in sorted({r["stairs"] for r in rows}):
        cols = [" / ".join(pct(at[p, n, h]) if (p, n, h) in at else "-" for h in heights) + " %" for p in names]
        lines.append(f"| {n} | " + " | ".join(cols) + " |")
    return "\n".join(lines)


def ship_md(data: dict) -> str:
    """An `eval.ship --json` file as a table (a line per row: its target, lowest and mean cell, the weakest cell, the
    verdict) and a line: how many rows pass."""
    lines = ["| row | target | low / mean | weakest cell | verdict |", "| --- | --- | ---: | --- | --- |"]
    for v in data["rows"]:
        low = ship.weakest(v)
        lines.append(
            f"| {v['row']} | {ship.target_text(v)} | {ship.low_mean_text(v)} | "
            f"{ship.cell_text(low)}: {pct(low['success_rate'])} % | {'**passes**' if v['passes'] else 'fails'} |"
        )
    passing = sum(v["passes"] for v in data["rows"])
    return "\n".join(lines) + f"\n\n{passing} of {len(data['rows'])} rows pass."


def draw(card: dict) -> list[Path]:
    """Writes the card's PNGs into its directory (`PLOTS`: those of the figures it has); returns their paths."""
    figs, out = card["figures"], []
    if "flights" in figs:
        data = figs["flights"]["data"][0]
        path = card["dir"] / PLOTS["flights"]
        sweep.heat_map(
            select.heat_rows(data),
            path,
            pyplot(),
            ylabel="stairs of the flight",
            panel_title="{}",
            title=f"{card['policy']}, {data['episodes']} episodes per cell (seeds {data['seed']}-"
            f"{data['seed'] + data['episodes'] - 1})",
        )
        out.append(path)
    for name in ("sweep", "long"):
        if name in figs:
            rows = [r for rs in figs[name]["data"] for r in rs]
            sweep.plot(rows, card["dir"] / PLOTS[name], tuple(figs[name].get("train_heights", (0.05, 0.15))))
            out.append(card["dir"] / PLOTS[name])
    return out


def link(path: Path, md: Path) -> str:
    """`path` relative to the markdown file `md`'s directory, with forward slashes."""
    return Path(os.path.relpath(path.resolve(), md.resolve().parent)).as_posix()


def figure_md(card: dict, name: str, md: Path, titled: bool = False) -> str:
    """One figure's block: its table, its PNG (where it has one) and a caption with command, run and data files
    (`titled`: a heading above it, and its sources and note in the caption; else the title leads the caption)."""
    fig = card["figures"].get(name)
    if fig is None:
        raise ValueError(f"{md}: block report:{name}, but the card {card['dir']} has no figure {name!r}")
    data, policy, title = fig["data"], card["policy"], fig.get("title", name)
    body = {
        "ship": lambda: ship_md(data[0]),
        "table4": lambda: table4_md(data[0], policy),
        "flights": lambda: flights_md(data[0]),
        "sweep": lambda: sweep_md(data[0], policy),
        "long": lambda: long_md(data, policy),
    }[name]()
    parts = [f"### {title}"] if titled else []
    parts.append(body)
    if name in PLOTS:
        parts.append(f"![{name}: {policy}]({link(card['dir'] / PLOTS[name], md)})")
    files = ", ".join(f"[`{f}`]({link(card['dir'] / f, md)})" for f in fig["files"])
    sources = ", ".join(f"`{s}`" for s in fig.get("source", []))
    note = f"; {fig['note']}" if titled and fig.get("note") else ""
    caption = f"`{fig['command']}`; {fig.get('run', '')}{note}; data: {files}"
    parts.append(
        f"*{caption} (copied from {sources}).*"
        if titled and sources
        else f"*{caption}.*"
        if titled
        else f"*{title}. {caption}.*"
    )
    return "\n\n".join(parts)


def block(card: dict, name: str, md: Path) -> str:
    """The text of block `name` for the markdown file `md`: one figure, or `card`: every figure with its source."""
    if name in FIGURES:
        return figure_md(card, name, md)
    if name != "card":
        raise ValueError(f"{md}: unknown block report:{name} (known: card, {', '.join(FIGURES)})")
    return "\n\n".join(figure_md(card, f, md, titled=True) for f in FIGURES if f in card["figures"])


def blocks(text: str, md: Path) -> list[tuple[str, int, int]]:
    """(NAME, start, end) of every marked block of `text`: the span between `<!-- report:NAME -->` and its
    `<!-- /report:NAME -->`. ValueError on a close without its open, a nested or unclosed block."""
    spans, open_ = [], None
    for m in MARKER.finditer(text):
        closing, name = m.group(1) == "/", m.group(2)
        line = text.count("\n", 0, m.start()) + 1
        if not closing and open_ is not None:
            raise ValueError(f"{md}:{line}: report:{name} opens inside report:{open_[0]}")
        if closing and (open_ is None or open_[0] != name):
            raise ValueError(f"{md}:{line}: /report:{name} closes no open report:{name}")
        if closing:
            spans.append((name, open_[1], m.start()))
            open_ = None
        else:
            open_ = (name, m.end())
    if open_ is not None:
        raise ValueError(f"{md}: report:{open_[0]} is never closed (<!-- /report:{open_[0]} -->)")
    return spans


def rewrite(text: str, card: dict, md: Path) -> tuple[str, list[str]]:
    """`text` with every marked block rewritten, and the names of the blocks whose text changed."""
    out, pos, changed = [], 0, []
    for name, start, end in blocks(text, md):
        new = "\n" + block(card, name, md) + "\n"  # an HTML comment line ends its own block: no blank lines needed
        if text[start:end] != new:
            changed.append(name)
        out += [text[pos:start], new]
        pos = end
    return "".join(out) + text[pos:], changed


def main(argv=None) -> int:
    p = ArgumentParser(
        prog="python -m eval.report", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--card", default="docs/results/card", help="the card directory (card.json and the files it names)")
    p.add_argument("--readme", default="README.md", help="a markdown file with report blocks ('' for none)")
    p.add_argument(
        "--results", default="docs/RESULTS.md", help="a second markdown file with report blocks ('' for none)"
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 with one line if a block differs from what would be written",
    )
    args = p.parse_args(argv)
    try:
        card = load_card(Path(args.card))
        docs = [Path(f) for f in (args.readme, args.results) if f]
        texts = {md: md.read_text() for md in docs}
        new = {md: rewrite(text, card, md) for md, text in texts.items()}
    except (ValueError, OSError, KeyError, TypeError, AttributeError, IndexError) as e:
        return fail(e)
    stale = [f"{md}: {', '.join(names)}" for md, (_, names) in new.items() if names]
    if args.check:
        if stale:
            print(f"stale report blocks (run python -m eval.report): {'; '.join(stale)}", file=sys.stderr)
            return 1
        return 0
    for path in draw(card):
        print(f"wrote {path}")
    for md, (text, names) in new.items():
        if names:
            md.write_text(text)
            print(f"rewrote {md}: {', '.join(names)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
