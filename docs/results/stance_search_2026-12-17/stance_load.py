"""Do failures begin with an unloaded stance foot? At each step's last settle tick (the swing foot still down),
the smallest vertical force of the three stance feet; counts steps and episodes where it is under THRESHOLD [N].
    python docs/results/stance_search_2026-12-17/stance_load.py POLICY EPISODES THRESHOLD STEPS:HEIGHT:TREAD ...
The stance search itself (`stance_search.patch`, `git apply` it) adds `stance_force` to the policy header's gait
fields; `docs/results/edge_reflex_2026-12-17/with_gait.py POLICY OUT stance_force=3` then makes the zero-shot copy
that `cells.py` ran."""
import sys
import numpy as np
from eval import episode
from eval.run import load_policy
from jaxstep import gait
from cells import course  # this folder's cell set-up

policy = load_policy(sys.argv[1])
orig = gait.tick_update
steps = []
def patched(plan, st, meas, foot_cmd, clipped, cfg):
    new = orig(plan, st, meas, foot_cmd, clipped, cfg)
    if int(st.tick[0]) == cfg.swing_start - 1:
        leg = int(plan.leg[0])
        fz = np.array(meas.foot_fz[0]); nz = np.array(meas.foot_nz[0])
        stance = [k for k in range(4) if k != leg]
        steps.append((min(fz[stance]), stance[int(np.argmin(fz[stance]))], min(nz[stance])))
    return new
gait.tick_update = patched
thr = float(sys.argv[3])
tot = {"succ": 0, "succ_low": 0, "fail": 0, "fail_low_last2": 0, "fail_low_any": 0, "steps": 0, "low_steps_succ": 0}
for cell in sys.argv[4:]:
    cfg, scene = course(policy, cell)
    for seed in range(int(sys.argv[2])):
        steps.clear()
        rec = episode.run_episodes(policy, scene, cfg, [seed], batch=1)[0]
        low = [s[0] < thr for s in steps]
        if rec["success"]:
            tot["succ"] += 1; tot["succ_low"] += any(low); tot["steps"] += len(steps); tot["low_steps_succ"] += sum(low)
        else:
            tot["fail"] += 1; tot["fail_low_last2"] += any(low[-2:]); tot["fail_low_any"] += any(low)
            print(cell, seed, "fell" if rec["fell"] else "timeout", [(round(a, 1), b, round(c, 2)) for a, b, c in steps[-3:]], flush=True)
    print(cell, tot, flush=True)
