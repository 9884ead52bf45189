"""One-off (eleventh session): apex h of each front-foot swing that starts within 0.15 m before the first riser
(x 0.5 m). python docs/results/focus_2026-12-16/front_apex.py POLICY STEPS HEIGHT TREAD EPISODES"""
import sys, numpy as np
from eval import episode
from eval.run import load_policy
from models import stairs
from jaxstep import task
P, n, h, t = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]); seeds = range(int(sys.argv[5]))
policy = load_policy(P); orig = policy.act; hs = []
def act(obs, step=0):
    a = orig(obs, step); leg, dx, dy, hh = task.action_to_step(a, policy.step_cfg)
    feet = obs[task.obs_slice("feet")].reshape(4, 3)
    if int(leg) < 2 and 0.35 <= feet[int(leg), 0] < 0.5 and feet[int(leg), 2] < 0.05: hs.append(float(hh))
    return a
policy.act = act
cfg = episode.on_own_gait(policy, episode.EpisodeConfig(height=h, stairs=stairs.StairsConfig(n_steps=n, tread=t)))
recs = episode.run_episodes(policy, episode.Scene(cfg.stairs), cfg, seeds)
print(n, h, "success", np.mean([r["success"] for r in recs]), "front-foot apex before the riser: mean", round(np.mean(hs), 3), "min", round(min(hs), 3), "n", len(hs))
