"""Successes per flight cell for several policy files (CPU twin, seeds 0 .. EPISODES-1, each on its own gait):
    python docs/results/stance_search_2026-12-17/cells.py EPISODES STEPS:HEIGHT:TREAD,... POLICY...
`course()` is the cell set-up the other scripts of this folder share."""
import sys

from eval import episode
from eval.run import load_policy
from models import stairs


def course(policy, cell: str):
    """'STEPS:HEIGHT:TREAD' -> (EpisodeConfig on the policy's own gait, Scene) of that flight."""
    n, h, t = cell.split(":")
    layout = stairs.StairsConfig(n_steps=int(n), tread=float(t))
    cfg = episode.on_own_gait(policy, episode.EpisodeConfig(height=float(h), stairs=layout))
    return cfg, episode.Scene(layout)


def main(n_eps: int, cells: list[str], paths: list[str]) -> None:
    policies = [load_policy(p) for p in paths]
    total = [0] * len(paths)
    for cell in cells:
        row = []
        for k, pol in enumerate(policies):
            cfg, scene = course(pol, cell)
            recs = episode.run_episodes(pol, scene, cfg, list(range(n_eps)), batch=10)
            row.append(sum(r["success"] for r in recs))
            total[k] += row[-1]
        print(cell, row, flush=True)
    print("total", total, flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2].split(","), sys.argv[3:])
