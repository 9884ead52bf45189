"""Per episode of one flight cell: success or fall, and the stable steps at which the slip reflex fired
(`StepResult.slip_caught`). Needs `slip_reflex.patch` applied (git apply), which is not in the tree:
    python docs/results/gait_timing_2026-12-18/slip_trace.py 4:0.15:0.35 0.015 6   # cell, slip_drop [m], episodes"""
import dataclasses, sys
import numpy as np
sys.path.insert(0, "docs/results/stance_search_2026-12-17")
from cells import course
from eval import episode
from eval.run import load_policy
pol = load_policy("models/sac_policy.npz")
pol.step_cfg = dataclasses.replace(pol.step_cfg, slip_drop=float(sys.argv[2]))
for cell in sys.argv[1].split(","):
    cfg, scene = course(pol, cell)
    cfg = episode.on_own_gait(pol, cfg)
    for seed in range(int(sys.argv[3])):
        t = episode.CpuTask(scene, cfg)
        xy, yaw = episode.start_noise(cfg, seed)
        obs = t.reset(cfg.height, xy, yaw)
        n = 0; slips = []
        while True:
            out = t.step(pol.act(obs, t.steps))
            obs = out.obs
            if out.result.slip_caught: slips.append(t.steps)
            v = out.verdict
            if bool(v.fell) or bool(v.success): break
        print(cell, seed, "success" if bool(v.success) else "FELL", "steps", t.steps, "slips at", slips, flush=True)
