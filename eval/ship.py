"""The shipping rule: the rows a policy file must pass to replace `models/sac_policy.npz`, in CPU MuJoCo.

    python -m eval.ship --policy runs/stairs/best_policy.npz --json ship.json
    python -m eval.ship --json ship.json          # the shipped policy's rows (docs/results/card/ship.json)
    python -m eval.ship --policy runs/stairs/best_policy.npz --against docs/results/card/ship.json

Every cell runs the deterministic actor for --episodes episodes (seeds --seed ..), all cells on one pool of
--workers processes; a cell that two rows share (Table 4's heights are single stairs too) runs once.

    row       cells                                                       passes when
    table4    a single stair at 7 / 10 / 13 cm                             each >= 99 %
    singles   a single stair at every cm from 3 to 17 cm                   each >= 97 %
    flights   2-4 stairs x 5 / 10 / 15 cm x treads 0.25 / 0.3 / 0.35 m     mean >= 95 %, each >= 85 %
    long      6 and 10 stairs x 5 / 10 / 15 cm, tread 0.3 m                each >= 90 %
    friction  1-4 stairs x 10 cm, tread 0.3 m, friction 0.6                each >= 90 %
    payload   1-4 stairs x 10 cm, tread 0.3 m, a 3 kg payload              each >= 90 %

Prints a line per row (its lowest and mean cell, the target, PASS or FAIL). --against FILE (an earlier
--json, e.g. of the shipped policy) adds, per row, whether this policy is at least as good on both figures:
the rule for replacing the file. --json writes every cell and verdict. Exit status 0 when every row given
passes (and, with --against, none is worse), 1 when one does not, 2 with one line for a bad flag or file.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from eval import parallel
from eval.run import add_worker_flags, check_run_flags, load_policy
from jaxstep import cpu_episode
from jaxstep.cli import ArgumentParser, check_writable, fail, write_atomic
from models import stairs


@dataclasses.dataclass(frozen=True)
class Row:
    """One row of the shipping rule: its cells and the success it needs [0-1]."""

    name: str
    cells: tuple[cpu_episode.EpisodeConfig, ...]
    floor: float  # every cell at least this
    mean_floor: float = 0.0  # and the cells' mean at least this


def _cell(height: float, n: int = 1, tread: float = 0.3, **physics) -> cpu_episode.EpisodeConfig:
    return cpu_episode.EpisodeConfig(height=height, stairs=stairs.StairsConfig(n_stairs=n, tread=tread), **physics)


def rule() -> list[Row]:
    """The shipping rule's rows, in the order they are printed."""
    cm = [0.05, 0.10, 0.15]
    return [
        Row("table4", tuple(_cell(h) for h in (0.07, 0.10, 0.13)), 0.99),
        Row("singles", tuple(_cell(round(0.01 * k, 2)) for k in range(3, 18)), 0.97),
        Row("flights", tuple(_cell(h, n, t) for n in (2, 3, 4) for t in (0.25, 0.3, 0.35) for h in cm), 0.85, 0.95),
        Row("long", tuple(_cell(h, n) for n in (6, 10) for h in cm), 0.90),
        Row("friction", tuple(_cell(0.10, n, friction=0.6) for n in (1, 2, 3, 4)), 0.90),
        Row("payload", tuple(_cell(0.10, n, payload=3.0) for n in (1, 2, 3, 4)), 0.90),
    ]


def cell_key(c: cpu_episode.EpisodeConfig) -> tuple:
    """What tells two cells apart: (height [m], stairs, tread [m], friction, payload [kg]); a single stair has no tread."""
    tread = c.stairs.tread if c.stairs.n_stairs > 1 else None
    return round(c.height, 6), c.stairs.n_stairs, tread, c.friction, c.payload


def cell_record(c: cpu_episode.EpisodeConfig, rate: float) -> dict:
    return {
        "height": c.height,
        "stairs": c.stairs.n_stairs,
        "tread": c.stairs.tread,
        "friction": c.friction,
        "payload": c.payload,
        "success_rate": rate,
    }


def judge(row: Row, rates: list[float], against: dict | None = None) -> dict:
    """A row's verdict from its cells' success rates [0-1]; `against`: the same row of an earlier verdict."""
    low, mean = float(min(rates)), float(np.mean(rates))
    verdict = {
        "row": row.name,
        "low": low,
        "mean": mean,
        "floor": row.floor,
        "mean_floor": row.mean_floor,
        "passes": low >= row.floor and mean >= row.mean_floor,
        "cells": [cell_record(c, r) for c, r in zip(row.cells, rates)],
    }
    if against is not None:
        verdict["as_good"] = low >= against["low"] and mean >= against["mean"]
    return verdict


def read_against(path: str) -> dict:
    """{row name: verdict} of an earlier --json; ValueError naming the file unless it is one."""
    try:
        data = json.loads(Path(path).read_text())
        return {v["row"]: v for v in data["rows"]}
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ValueError(f"--against {path}: not an eval.ship --json file ({e})") from None


def target_text(v: dict) -> str:
    """A verdict's target as text: 'each >= 99 %', or 'each >= 85 %, mean >= 95 %'."""
    t = f"each >= {100 * v['floor']:.0f} %"
    return t + (f", mean >= {100 * v['mean_floor']:.0f} %" if v["mean_floor"] else "")


def low_mean_text(v: dict) -> str:
    """A verdict's lowest and mean cell as text: '29 / 90.7 %'."""
    return f"{100 * v['low']:.0f} / {100 * v['mean']:.1f} %"


def cell_text(c: dict) -> str:
    """A cell record as text: '11 cm', '4 x 15 cm, tread 0.35 m', '10 cm, friction 0.6', '10 cm, 3 kg payload'."""
    cm = f"{100 * c['height']:.0f} cm"
    text = cm if c["stairs"] == 1 else f"{c['stairs']} x {cm}, tread {c['tread']:g} m"
    if c.get("friction") is not None:
        text += f", friction {c['friction']:g}"
    if c.get("payload"):
        text += f", {c['payload']:g} kg payload"
    return text


def weakest(v: dict) -> dict:
    """The verdict's cell with the lowest success (the first of equals)."""
    return min(v["cells"], key=lambda c: c["success_rate"])


def line(v: dict) -> str:
    good = "" if "as_good" not in v else ("  as good as --against" if v["as_good"] else "  WORSE than --against")
    verdict = "PASS" if v["passes"] else "FAIL"
    return f"{v['row']:>9}  low {100 * v['low']:5.1f} %  mean {100 * v['mean']:5.1f} %  ({target_text(v)})  {verdict}{good}"


def main(argv=None) -> int:
    p = ArgumentParser(
        prog="python -m eval.ship", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--policy", default="sac", help="a policy file, or sac (the shipped one)")
    names = [r.name for r in rule()]
    p.add_argument(
        "--rows", default=",".join(names), help=f"comma list of rows to run (default: all: {','.join(names)})"
    )
    p.add_argument("--episodes", type=int, default=100, help="episodes per cell (the rule: 100)")
    p.add_argument("--seed", type=int, default=0, help="the first cell's seed (the rule: 0)")
    p.add_argument("--against", default=None, help="an earlier --json: is this policy at least as good on every row")
    p.add_argument("--json", dest="json_out", default=None, help="write every cell and verdict here")
    add_worker_flags(p)
    args = p.parse_args(argv)
    try:
        check_run_flags(args)
        wanted = [r.strip() for r in args.rows.split(",") if r.strip()]
        bad = sorted(set(wanted) - set(names))
        if bad or not wanted:
            raise ValueError(f"--rows: each of {', '.join(names)}, got {args.rows!r}")
        rows = [r for r in rule() if r.name in wanted]
        against = read_against(args.against) if args.against else None
        if against is not None and set(wanted) - set(against):
            raise ValueError(f"--against {args.against}: has no row {', '.join(sorted(set(wanted) - set(against)))}")
        out = check_writable(args.json_out, "--json") if args.json_out else None
        policy = load_policy(args.policy)
    except (ValueError, OSError) as e:
        return fail(e)
    unique = {cell_key(c): c for r in rows for c in r.cells}
    keys = list(unique)
    seeds = range(args.seed, args.seed + args.episodes)
    results = parallel.run_jobs([(policy, unique[k], seeds) for k in keys], args.workers, args.progress, desc="ship")
    rate = {k: cpu_episode.summarize(r)["success_rate"] for k, r in zip(keys, results)}
    verdicts = [
        judge(r, [rate[cell_key(c)] for c in r.cells], None if against is None else against[r.name]) for r in rows
    ]
    for v in verdicts:
        print(line(v))
    ok = all(v["passes"] and v.get("as_good", True) for v in verdicts)
    print(f"{'passes' if ok else 'fails'} the shipping rule{' against ' + args.against if against else ''}")
    if out is not None:
        data = {
            "policy": str(args.policy),
            "episodes": args.episodes,
            "seed": args.seed,
            "passes": ok,
            "rows": verdicts,
        }
        write_atomic(out, json.dumps(data, indent=1))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
