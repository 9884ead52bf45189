"""Gradient updates per batched env step that keep the learner's share of a training step at or under
a target, from a `train.profile` result.

    python scripts/pick_updates.py PROFILE.json RECIPE NUM_ENVS SHARE   prints the updates for RECIPE
    python scripts/pick_updates.py PROFILE.json best NUM_ENVS SHARE     prints "BATCH UPDATES": of the
        profiled recipes, the one that makes the most updates per batched step (the most samples on a tie)

Updates are clamped to [8, 1024]; a missing or broken profile prints the fallback 16 (with batch 512). The
most updates, not the most samples: SAC here learns by its updates per env step (docs/RESULTS.md, "On a GPU
the learner must be fed as on the CPU")."""

import json
import math
import sys


def pick(profile: dict, recipe: str, num_envs: int, share: float) -> int:
    acting = profile["acting"][str(num_envs)]["s_per_batched_step"]
    learn = profile["learning"][recipe]
    per_update = learn["s_per_batched_step"] / learn["updates"]
    # learner / (acting + learner) <= share  <=>  learner <= acting * share / (1 - share)
    return max(8, min(1024, math.floor(acting * share / (1.0 - share) / per_update)))


def best(profile: dict, num_envs: int, share: float) -> tuple[int, int]:
    """(batch size, updates) of the recipe that makes the most updates per batched step (on a tie, the one that
    samples the most transitions)."""
    picks = [(learn["batch_size"], pick(profile, name, num_envs, share)) for name, learn in profile["learning"].items()]
    return max(picks, key=lambda bu: (bu[1], bu[0] * bu[1]))


if __name__ == "__main__":
    path, recipe, n, share = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
    try:
        prof = json.load(open(path))
        print(" ".join(map(str, best(prof, n, share))) if recipe == "best" else pick(prof, recipe, n, share))
    except (OSError, KeyError, ValueError, ZeroDivisionError) as e:
        print(f"pick_updates: {e!r}; falling back to 16", file=sys.stderr)
        print("512 16" if recipe == "best" else 16)
