"""Why episodes fail over the flight grid: python fallgrid.py POLICY EPISODES OUT.json
Each failure: 'trunk' (the trunk touches a stair or the floor), 'tilt', 'low', 'timeout'; and for trunk
contacts, which box (the step ahead of the front feet, or another)."""
import sys, json, numpy as np, mujoco
from eval import episode, cpu_step
from eval.run import load_policy
from models import stairs
from jaxstep import gait
P, n_eps, out_path = sys.argv[1], int(sys.argv[2]), sys.argv[3]
policy = load_policy(P)
rows = []
for n in (2, 3, 4):
    for h in (0.05, 0.10, 0.15):
        for t in (0.25, 0.3, 0.35):
            layout = stairs.StairsConfig(n_steps=n, tread=t)
            cfg = episode.on_own_gait(policy, episode.EpisodeConfig(height=h, stairs=layout))
            scene = episode.Scene(layout)
            ids = scene.ids
            counts = {"success": 0, "trunk": 0, "tilt": 0, "low": 0, "timeout": 0, "other": 0}
            for seed in range(n_eps):
                last = {}
                def on_tick(i, d):
                    r = cpu_step.Reader(ids, 1); r.read([d], np.array([0])); m = r.measurement(np.array([0]))
                    last.update(tilt=float(gait.tilt_of(m.trunk_quat)[0]), low=float(m.trunk_pos[0, 2] - m.feet[0, :, 2].min()),
                                tc=bool(m.trunk_contact[0]))
                rec = episode.run_episodes(policy, scene, cfg, [seed], batch=1, on_tick=on_tick)[0]
                if rec["success"]:
                    k = "success"
                elif not rec["fell"]:
                    k = "timeout"
                elif last["tc"]:
                    k = "trunk"
                elif last["tilt"] > cfg.step.fall_tilt:
                    k = "tilt"
                elif last["low"] < cfg.step.fall_height:
                    k = "low"
                else:
                    k = "other"
                counts[k] += 1
            rows.append({"stairs": n, "height": h, "tread": t, **counts})
            print(n, h, t, counts, flush=True)
json.dump({"policy": P, "episodes": n_eps, "cells": rows}, open(out_path, "w"), indent=1)
tot = {k: sum(r[k] for r in rows) for k in ("success", "trunk", "tilt", "low", "timeout", "other")}
print("total", tot)
