"""Choose among a run's checkpoints: every policy file of `train.sac`'s `policies/` over one grid of courses.

    python -m eval.select --run runs/fl --heights 0.05,0.10,0.15 --stairs 1,2,3,4 --treads 0.25,0.3,0.35 --episodes 10

Each policy file (RUN/policies/policy_STEP.npz, or the files --policies names) runs deterministically in CPU
MuJoCo on every (height x steps x tread) cell (a single stair, which has no tread, once), episodes seed ..
seed + episodes - 1 per cell, all on one pool of --workers processes. Prints a row per policy (success over
all cells, over each flight length and its worst cell) and writes OUT (default RUN/select.json): every cell of
every policy and the best policy, the one with the highest mean success (ties: the later one). With
--single-floor F the best is chosen among the policies that climb every single stair of the grid at >= F, and
only if none does among all (the whole shipping rule is `eval.ship`'s). --single-heights adds
single stairs at more heights to that floor (not to the mean), so that one run checks single stairs at
every centimetre, where a grid of three heights can step over a height that one policy falls at:

    python -m eval.select --run runs/fl --episodes 100 --single-heights 0.05:0.15:0.01 --single-floor 0.95

--plot PNG draws the best policy's grid as a heat map of success over (height x stairs), a panel per tread;
with --replot it is drawn from an existing --out file, without running an episode:

    python -m eval.select --out runs/fl/select.json --replot --plot runs/fl/select.png

--goal-horizon H runs every file with its body-frame goal read within H m instead of its trained horizon
(`eval.policy.Policy.with_goal_horizon`); OUT records H (null: each file's own). The training success
of a checkpoint counts the stochastic actor on the drawn courses; this is the deterministic policy a user
would ship.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from pathlib import Path

import numpy as np

from jaxstep import cpu_episode
from eval import parallel, sweep
from eval.run import add_goal_horizon_flag, add_worker_flags, check_run_flags, load_policy
from eval.sweep import parse_stairs, parse_heights
from jaxstep.cli import (
    ArgumentParser,
    check_figure,
    check_writable,
    fail,
    pyplot,
    write_atomic,
)
from models import stairs


def parse_treads(text: str) -> list[float]:
    """'0.25,0.3' -> [0.25, 0.3] [m], each within the flights' tread limits."""
    try:
        treads = [float(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"--treads: expected a comma list of treads in m, got {text!r}") from None
    if not treads or not all(math.isfinite(t) and stairs.MIN_TREAD <= t <= stairs.MAX_TREAD for t in treads):
        raise ValueError(f"--treads: each tread is {stairs.MIN_TREAD} to {stairs.MAX_TREAD} m, got {text!r}")
    return treads


def policy_files(run: Path | None, paths: list[str]) -> list[Path]:
    """The policy files to compare: `paths`, else RUN/policies/policy_*.npz in order of their step."""
    if paths:
        files = [Path(p) for p in paths]
    elif run is not None:
        files = sorted((run / "policies").glob("policy_*.npz"))
        if not files:
            raise ValueError(f"no policy files in {run / 'policies'}")
    else:
        raise ValueError("give --run or --policies")
    missing = [str(p) for p in files if not p.is_file()]
    if missing:
        raise ValueError(f"policy file not found: {missing[0]}")
    return files


def cells(heights, flights, treads) -> list[cpu_episode.EpisodeConfig]:
    """The grid's episode configs, heights fastest; a single stair (no tread) once, at the first tread."""
    return [
        cpu_episode.EpisodeConfig(height=float(h), stairs=stairs.StairsConfig(n_stairs=n, tread=t))
        for n, t, h in itertools.product(flights, treads, heights)
        if n > 1 or t == treads[0]
    ]


def extra_singles(heights, grid: list[cpu_episode.EpisodeConfig]) -> list[cpu_episode.EpisodeConfig]:
    """Single stairs at `heights` [m] that the grid does not already run (`--single-heights`)."""
    have = {round(c.height, 6) for c in grid if c.stairs.n_stairs == 1}
    return cells([h for h in heights if round(float(h), 6) not in have], [1], [grid[0].stairs.tread])


def summarize(name: str, cfgs, results, n_grid: int | None = None) -> dict:
    """A policy's row: mean success over the grid's cells (the first `n_grid` of `cfgs`; all by default),
    per flight length, its worst cell, and every cell (those past the grid, `extra_singles`, marked
    `"extra": true`: they count for `single_stair_low` only)."""
    rates = [cpu_episode.summarize(r)["success_rate"] for r in results]
    n_grid = len(cfgs) if n_grid is None else n_grid
    grid_rates = rates[:n_grid]
    by_stairs = {}
    for c, rate in zip(cfgs, grid_rates):
        by_stairs.setdefault(c.stairs.n_stairs, []).append(rate)
    worst = int(np.argmin(grid_rates))
    return {
        "policy": name,
        "mean_success": float(np.mean(grid_rates)),
        "by_stairs": {str(n): float(np.mean(v)) for n, v in by_stairs.items()},
        "worst": {
            "height": cfgs[worst].height,
            "stairs": cfgs[worst].stairs.n_stairs,
            "tread": cfgs[worst].stairs.tread,
            "success_rate": rates[worst],
        },
        "cells": [
            {
                "height": c.height,
                "stairs": c.stairs.n_stairs,
                "tread": c.stairs.tread,
                "success_rate": r,
                **({"extra": True} if i >= n_grid else {}),
            }
            for i, (c, r) in enumerate(zip(cfgs, rates))
        ],
    }


def single_stair_low(row: dict) -> float:
    """A row's lowest single-stair success (1.0 when the grid has no single stair)."""
    return min((c["success_rate"] for c in row["cells"] if c["stairs"] == 1), default=1.0)


def pick(rows: list[dict], single_floor: float = 0.0) -> int:
    """Index of the best row: the highest mean success among the rows whose every single stair reaches
    `single_floor` (all rows when none does); ties go to the later row (the later checkpoint)."""
    eligible = [i for i, r in enumerate(rows) if single_stair_low(r) >= single_floor] or list(range(len(rows)))
    return max(eligible, key=lambda i: (rows[i]["mean_success"], i))


def heat_rows(data: dict, policy: str | None = None) -> list[dict]:
    """`eval.sweep.heat_map`'s rows for one policy of select's JSON `data` (default: its best), a panel per
    tread of the flights: each flight cell in its tread's panel, each single stair (no tread) in every panel,
    the --single-heights extras left out (the panels share the grid's heights)."""
    name = data["best"] if policy is None else policy
    row = next((r for r in data["policies"] if r["policy"] == name), None)
    if row is None:
        raise ValueError(f"no policy {name!r} in the select file")
    grid = [c for c in row["cells"] if not c.get("extra", False)]
    treads = sorted({c["tread"] for c in grid if c["stairs"] > 1}) or sorted({c["tread"] for c in grid})
    return [
        {
            "policy": f"tread {t:g} m",
            "height": c["height"],
            "stairs": c["stairs"],
            "tread": t,
            "friction": stairs.NOMINAL_FRICTION,
            "success_rate": c["success_rate"],
        }
        for t in treads
        for c in grid
        if c["stairs"] == 1 or c["tread"] == t
    ]


def plot(data: dict, path: Path, policy: str | None = None) -> None:
    """Heat map PNG of one policy's grid (default: the best), a panel per tread (`heat_rows`)."""
    plt = pyplot()

    name = data["best"] if policy is None else policy
    sweep.heat_map(
        heat_rows(data, name),
        path,
        plt,
        ylabel="stairs of the flight (1: a single stair)",
        panel_title="{}",
        title=f"{Path(name).name}, {data['episodes']} episodes per cell (seeds {data['seed']}-"
        f"{data['seed'] + data['episodes'] - 1})",
    )


def main(argv=None) -> int:
    p = ArgumentParser(
        prog="python -m eval.select", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--run", default=None, help="a train.sac --out directory: compares its policies/policy_*.npz")
    p.add_argument("--policies", nargs="*", default=[], help="policy files to compare instead")
    p.add_argument("--heights", default="0.05,0.10,0.15", help="lo:hi:step or a comma list [m]")
    p.add_argument("--stairs", default="1,2,3,4", help="comma list of flight lengths")
    p.add_argument("--treads", default="0.25,0.3,0.35", help="comma list of treads [m]")
    p.add_argument("--episodes", type=int, default=10, help="episodes per cell")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--single-floor",
        type=float,
        default=0.0,
        help="choose the best among the policies whose every single stair reaches this success (0-1)",
    )
    p.add_argument(
        "--single-heights",
        default="",
        help="lo:hi:step or a comma list [m]: single stairs at these heights too, for --single-floor "
        "and the report, not the mean (default: only the grid's)",
    )
    p.add_argument("--out", default=None, help="JSON file (default: RUN/select.json)")
    p.add_argument("--plot", default=None, help="PNG file: a heat map of the best policy's grid, a panel per tread")
    p.add_argument(
        "--replot", action="store_true", help="run no episode: draw --plot from the existing --out (or RUN/select.json)"
    )
    add_goal_horizon_flag(p)
    add_worker_flags(p)
    args = p.parse_args(argv)
    if args.replot:
        return replot(args)
    try:
        check_run_flags(args)
        if not 0.0 <= args.single_floor <= 1.0:
            raise ValueError(f"--single-floor: a success rate from 0 to 1, got {args.single_floor}")
        run = Path(args.run) if args.run else None
        files = policy_files(run, args.policies)
        cfgs = cells(parse_heights(args.heights), parse_stairs(args.stairs), parse_treads(args.treads))
        n_grid = len(cfgs)
        if args.single_heights:
            cfgs += extra_singles(parse_heights(args.single_heights, "--single-heights"), cfgs)
        out = check_writable(select_file(args, "give --out with --policies"), "--out")
        if args.plot:
            check_figure(args.plot, "--plot")
        policies = [load_policy(str(f), goal_horizon=args.goal_horizon) for f in files]
    except (ValueError, OSError) as e:
        return fail(e)
    jobs = [(pol, c, range(args.seed, args.seed + args.episodes)) for pol in policies for c in cfgs]
    results = parallel.run_jobs(jobs, args.workers, args.progress, desc="select")
    rows = [summarize(str(f), cfgs, results[i * len(cfgs) : (i + 1) * len(cfgs)], n_grid) for i, f in enumerate(files)]
    best = pick(rows, args.single_floor)
    for r in rows:
        steps = " ".join(f"{n}:{100 * v:3.0f}%" for n, v in r["by_stairs"].items())
        w = r["worst"]
        print(
            f"{Path(r['policy']).name:>24}  mean {100 * r['mean_success']:5.1f} %  {steps}  worst "
            f"{100 * w['success_rate']:.0f} % ({w['stairs']} x {100 * w['height']:g} cm, tread {w['tread']:g})"
            f"  single >= {100 * single_stair_low(r):.0f} %"
        )
    print(f"best: {rows[best]['policy']}")
    data = {
        "episodes": args.episodes,
        "seed": args.seed,
        "single_floor": args.single_floor,
        "goal_horizon": args.goal_horizon,
        "single_heights": sorted({c["height"] for c in rows[0]["cells"] if c["stairs"] == 1}),
        "best": rows[best]["policy"],
        "policies": rows,
    }
    write_atomic(out, json.dumps(data, indent=1))
    if args.plot:
        plot(data, Path(args.plot))
        print(f"wrote {out} and {args.plot}")
    return 0


def select_file(args, missing: str) -> Path:
    """The select JSON: --out, else RUN/select.json; ValueError(`missing`) with neither."""
    if args.out:
        return Path(args.out)
    if args.run:
        return Path(args.run) / "select.json"
    raise ValueError(missing)


def replot(args) -> int:
    """--replot: the heat map of an existing select file, no episode run."""
    try:
        if not args.plot:
            raise ValueError("--replot draws --plot: give --plot PNG")
        check_figure(args.plot, "--plot")
        plot(
            json.loads(select_file(args, "--replot: give --out (the select file) or --run").read_text()),
            Path(args.plot),
        )
    except (ValueError, OSError, KeyError, json.JSONDecodeError) as e:
        return fail(e)
    print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
