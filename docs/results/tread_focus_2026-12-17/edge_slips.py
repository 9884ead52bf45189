"""Why flights fail: for each failed episode, whether a stance foot slid down a riser just before the fall.

    python docs/results/tread_focus_2026-12-17/edge_slips.py POLICY EPISODES STEPS:HEIGHT:TREAD ...

A foot "slid off an edge" when, over the last 30 control ticks, it is not the highest-rising foot (the one
swinging) and its height dropped by more than 2 cm while it stood within 3 cm of a riser's edge in x.
Prints one line per failure and a count per cell (CPU twin, seeds 0 .. EPISODES-1)."""
import sys

import numpy as np

from eval import cpu_step, episode
from eval.run import load_policy
from models import stairs

WINDOW, DROP, NEAR = 30, 0.02, 0.03
policy = load_policy(sys.argv[1])
for cell in sys.argv[3:]:
    n, h, t = cell.split(":")
    n, h, t = int(n), float(h), float(t)
    layout = stairs.StairsConfig(n_steps=n, tread=t)
    cfg = episode.on_own_gait(policy, episode.EpisodeConfig(height=h, stairs=layout))
    scene = episode.Scene(layout)
    edges = layout.riser_x + t * np.arange(n)
    counts = {"fail": 0, "edge slip": 0, "timeout": 0}
    for seed in range(int(sys.argv[2])):
        feet = []

        def on_tick(i, d):
            r = cpu_step.Reader(scene.ids, 1)
            r.read([d], np.array([0]))
            feet.append(np.array(r.measurement(np.array([0])).feet[0]))

        rec = episode.run_episodes(policy, scene, cfg, [seed], batch=1, on_tick=on_tick)[0]
        if rec["success"]:
            continue
        counts["fail"] += 1
        if not rec["fell"]:
            counts["timeout"] += 1
            continue
        win = np.array(feet[-WINDOW:])  # (T, 4, 3)
        rise = win[-1, :, 2] - win[:, :, 2].min(axis=0)
        drop = win[:, :, 2].max(axis=0) - win[-1, :, 2]
        near = np.abs(win[0, :, 0, None] - edges[None, :]).min(axis=1) < NEAR
        slid = [k for k in range(4) if k != int(np.argmax(rise)) and drop[k] > DROP and near[k]]
        counts["edge slip"] += bool(slid)
        print(cell, seed, "slid" if slid else "fell", "legs", slid, "drop", np.round(drop, 3),
              "x", np.round(win[0, :, 0], 3), flush=True)
    print(cell, counts, flush=True)
