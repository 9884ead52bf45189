"""For each failed episode, its last two stable steps tick by tick (every 3rd tick): each foot's drop below its
commanded start [cm] (negative: raised), the trunk's tilt [rad], the feet's vertical forces [N], T once touched.
    python docs/results/stance_search_2026-12-17/trace_slip.py POLICY EPISODES STEPS:HEIGHT:TREAD ...
(CPU twin, seeds 0 .. EPISODES-1; reads the twin's tick flags by wrapping gait.tick_update.)"""
import sys
import numpy as np
from eval import episode
from eval.run import load_policy
from jaxstep import gait
from cells import course  # this folder's cell set-up

policy = load_policy(sys.argv[1])
orig = gait.tick_update
log = []
def patched(plan, st, meas, foot_cmd, clipped, cfg):
    new = orig(plan, st, meas, foot_cmd, clipped, cfg)
    log.append((int(st.tick[0]), int(plan.leg[0]), np.array(meas.feet[0, :, 2]), np.array(plan.feet0[0, :, 2]),
                float(gait.tilt_of(meas.trunk_quat)[0]), bool(new.touched[0]), np.array(meas.foot_fz[0]),
                np.array(meas.feet[0, :, 0])))
    return new
gait.tick_update = patched
for cell in sys.argv[3:]:
    cfg, scene = course(policy, cell)
    for seed in range(int(sys.argv[2])):
        log.clear()
        rec = episode.run_episodes(policy, scene, cfg, [seed], batch=1)[0]
        if rec["success"]:
            continue
        # last step: from the last tick==0
        starts = [k for k, r in enumerate(log) if r[0] == 0]
        for s0 in starts[-2:]:
            last = log[s0:]
            if s0 != starts[-1]:
                last = log[s0:starts[-1]]
            leg = last[0][1]
            print(f"{cell} seed {seed} step leg {leg} ticks {len(last)} feet0 z {np.round(last[0][3],3)} x {np.round(last[0][7],3)}")
            for tk, lg, z, z0, tilt, touched, fz, x in last[::3] + [last[-1]]:
                drop = z0 - z
                print(f"   t{tk:3d} {'T' if touched else ' '} drop {np.round(drop*100,1)} cm tilt {tilt:.2f} fz {np.round(fz,0)}")
