"""Training success (stochastic) of a train.sac run per 20k env steps, split by the flight's length:
    python docs/results/long_finetune_2026-12-18/per_length.py runs/grL/episodes.json
Reads the run's episodes.json (one record per finished episode: env_step, stairs, success, ...)."""

import collections
import json
import sys


def main(path: str, bin_steps: int = 20_000) -> None:
    rows = collections.defaultdict(lambda: collections.defaultdict(list))
    with open(path) as f:
        episodes = json.load(f)
    for e in episodes:
        group = "1-4" if e["stairs"] <= 4 else ("5-7" if e["stairs"] <= 7 else "8-10")
        rows[e["env_step"] // bin_steps][group].append(e["success"])
    print("env steps      " + "".join(f"{g:>16}" for g in ("1-4", "5-7", "8-10")))
    for b in sorted(rows):
        cells = [rows[b].get(g, []) for g in ("1-4", "5-7", "8-10")]
        print(f"{b * bin_steps // 1000:4d}k-{(b + 1) * bin_steps // 1000:4d}k " + "".join(
            f"{(100 * sum(c) / len(c) if c else float('nan')):9.0f} % /{len(c):4d}" for c in cells))


if __name__ == "__main__":
    main(sys.argv[1])
