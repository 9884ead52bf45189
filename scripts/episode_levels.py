"""Where a run's training episodes were played: episodes and success at each curriculum level, and how many
met the courses the shipping rule's hardest rows ask for (single stairs of 13.5 cm and more, flights of 6 and
of 8 or more stairs), and how many were played at friction 0.65 or less or drawn from the whole ranges
(`--curriculum-full-share`), with their success.

    python scripts/episode_levels.py runs/stairs/episodes.json
"""

import json
import sys

import numpy as np


def main(path: str, window: int = 20_000) -> None:
    e = json.load(open(path))
    level = np.array([x["level"] for x in e])
    height = np.array([x["height"] for x in e])
    stairs = np.array([x["stairs"] for x in e])
    success = np.array([x["success"] for x in e])
    levels = int(level.max()) + 1
    print("episodes", len(e), "by level", np.bincount(level, minlength=levels).tolist())
    print(
        "success by level",
        [round(float(success[level == k].mean()), 2) if (level == k).any() else None for k in range(levels)],
    )
    print(f"max height {height.max():.3f}, max stairs {stairs.max()}")
    print(
        f"singles >= 13.5 cm: {np.sum((stairs == 1) & (height >= 0.135))}; flights >= 8: {np.sum(stairs >= 8)}; "
        f">= 6: {np.sum(stairs >= 6)}"
    )
    if "friction" in e[0]:
        friction = np.array([x["friction"] for x in e])
        low = friction <= 0.65
        print(
            f"min friction {friction.min():.2f}; friction <= 0.65: {low.sum()} episodes, success {_rate(success[low])}"
        )
    if "full" in e[0]:
        full = np.array([bool(x["full"]) for x in e])
        print(f"full-range draws: {full.sum()} episodes, success {_rate(success[full])}")
    last = [x["level"] for x in e if x["env_step"] > e[-1]["env_step"] - window]
    print(f"last {window // 1000}k env steps: levels", np.bincount(last, minlength=levels).tolist())


def _rate(wins: np.ndarray) -> str:
    return f"{wins.mean():.2f}" if wins.size else "-"


if __name__ == "__main__":
    main(sys.argv[1])
