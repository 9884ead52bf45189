"""Gradient updates per batched env step that keep the learner's share of a training step at or under
a target, from a `train.profile` result: python scripts/pick_updates.py PROFILE.json RECIPE NUM_ENVS SHARE

Prints the count (clamped to [8, 256]); prints the fallback 16 if the profile is missing or broken."""

import json
import math
import sys


def pick(profile: dict, recipe: str, num_envs: int, share: float) -> int:
    acting = profile["acting"][str(num_envs)]["s_per_batched_step"]
    learn = profile["learning"][recipe]
    per_update = learn["s_per_batched_step"] / learn["updates"]
    # learner / (acting + learner) <= share  <=>  learner <= acting * share / (1 - share)
    return max(8, min(256, math.floor(acting * share / (1.0 - share) / per_update)))


if __name__ == "__main__":
    path, recipe, n, share = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
    try:
        print(pick(json.load(open(path)), recipe, n, share))
    except (OSError, KeyError, ValueError, ZeroDivisionError) as e:
        print(f"pick_updates: {e!r}; falling back to 16", file=sys.stderr)
        print(16)
