"""The paper's Table 4 protocol: 100 episodes each at 7, 10 and 13 cm, beside the paper's figures.

    python -m eval.table4                                     # the shipped SAC policy and both crawls
    python -m eval.table4 --policy runs/sac/policy.npz --json table4.json
    python -m eval.table4 --policy baseline --compare '' --episodes 20

Rows {policy, height, episodes, success_rate, falls, mean_steps} for the given policy and the scripted
crawls of --compare, in CPU MuJoCo, on --workers processes. The crawls run on the policy file's gait
(the paper's "stable gait only" ablation: the same stable step, no learnt policy), or the one the gait
flags (--pitch-gain, --max-pitch, --stand-height, --stand-drop) set.
"""

from __future__ import annotations

import argparse
import json
import sys

from jaxstep import cpu_episode
from eval import parallel
from eval.run import (
    POLICY_HELP,
    add_gait_flags,
    add_goal_horizon_flag,
    add_worker_flags,
    check_run_flags,
    load_beside_crawls,
    scripted_policies,
)
from jaxstep.cli import ArgumentParser, check_writable, fail, write_atomic

PAPER = {0.07: 0.98, 0.10: 0.93, 0.13: 0.65}  # Table 4: CoppeliaSim, SAC trained on a fixed 10 cm stair


def table(policies, episodes: int, seed: int, workers: int = 1, progress: bool = False) -> list[dict]:
    """Rows (policy, height, summary) of every policy at every height, all on one pool of workers."""
    jobs = [
        (pol, cpu_episode.EpisodeConfig(height=height), range(seed, seed + episodes))
        for pol in policies
        for height in PAPER
    ]
    results = parallel.run_jobs(jobs, workers, progress, desc="table 4")
    return [
        {
            "policy": pol.name,
            "height": cfg.height,
            **cpu_episode.gait_record(pol, cfg),
            **cpu_episode.summarize(records),
        }
        for (pol, cfg, _), records in zip(jobs, results)
    ]


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'policy':>10} {'height':>7} {'success':>8} {'paper':>6} {'falls':>6} {'mean steps':>10}"]
    for r in rows:
        steps = f"{r['mean_steps']:.1f}" if r["mean_steps"] is not None else "-"
        lines.append(
            f"{r['policy']:>10} {100 * r['height']:5.0f}cm {100 * r['success_rate']:7.0f}% "
            f"{100 * PAPER[r['height']]:5.0f}% {r['falls']:>6} {steps:>10}"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    p = ArgumentParser(
        prog="python -m eval.table4", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--policy", default="sac", help=POLICY_HELP)
    p.add_argument(
        "--compare",
        default="baseline,edge-aware",
        help="comma list of scripted crawls evaluated beside it ('baseline', 'edge-aware'; '' for none)",
    )
    p.add_argument("--episodes", type=int, default=100, help="episodes per height (paper: 100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", dest="json_out", default=None)
    add_gait_flags(p)
    add_goal_horizon_flag(p)
    add_worker_flags(p)
    args = p.parse_args(argv)
    try:
        check_run_flags(args)
        if args.json_out:
            check_writable(args.json_out, "--json")
        policy, crawl_step = load_beside_crawls(args.policy, args)
        policies = [policy] + scripted_policies(args.compare, args.policy, step_cfg=crawl_step)
    except (ValueError, OSError) as e:
        return fail(e)
    rows = table(policies, args.episodes, args.seed, args.workers, args.progress)
    print(format_rows(rows))
    if args.json_out:
        write_atomic(args.json_out, json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
