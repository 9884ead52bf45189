"""One-off diagnostic (2026-12-15, seventh session; docs/RESULTS.md): gh3r's 431k policy on 4 x 15 cm flights
(tread 0.3 m, seeds 0-9, CPU twin) with the goal of an N-step flight of the same height and tread in its
place (the observation, eq. 4 and the success test all use it; the stairs are the real 4-step flight's):
read only the falls and where they happen.

    python docs/results/stand_drop_2026-12-15/diag_goal.py 4   # its own goal
    python docs/results/stand_drop_2026-12-15/diag_goal.py 2   # the goal of a 2-step flight
"""
import sys

import numpy as np

from eval import episode
from eval.run import load_policy
from models import stairs

shown_steps = int(sys.argv[1])
real_goal = stairs.goal_position
episode.stairs.goal_position = lambda h, layout, tread, steps: real_goal(h, layout, tread, np.int64(shown_steps))
policy = load_policy("docs/results/goal_horizon_2026-12-15/policy_gh3r_431k.npz")
cfg = episode.on_own_gait(policy, episode.EpisodeConfig(height=0.15, stairs=stairs.StairsConfig(n_steps=4, tread=0.3)))
records = episode.run_episodes(policy, episode.Scene(cfg.stairs), cfg, range(10))
print(f"goal of {shown_steps} steps shown: falls {sum(r['fell'] for r in records)} / 10, CoM x at the end "
      f"{[round(r['final_x'], 2) for r in records]} m, stable steps {[r['steps'] for r in records]}")
