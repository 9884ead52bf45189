"""A policy on other gait settings than it was trained on: python gaitswap.py POLICY EPISODES key=val... -- CELL..."""
import sys, dataclasses
from eval import episode
from eval.run import load_policy
from models import stairs
args = sys.argv[1:]; P, n_eps = args[0], int(args[1]); k = args.index("--")
kw = {a.split("=")[0]: float(a.split("=")[1]) for a in args[2:k]}
policy = load_policy(P)
policy.step_cfg = dataclasses.replace(policy.step_cfg, **kw)
tot = 0; cnt = 0
for cell in args[k + 1:]:
    n, h, t = cell.split(":"); n, h, t = int(n), float(h), float(t)
    layout = stairs.StairsConfig(n_steps=n, tread=t)
    cfg = episode.EpisodeConfig(height=h, stairs=layout)
    recs = episode.run_episodes(policy, episode.Scene(layout), cfg, range(n_eps), batch=n_eps)
    s = sum(r["success"] for r in recs); tot += s; cnt += n_eps
    print(kw, cell, f"{s}/{n_eps}", flush=True)
print(kw, "total", f"{tot}/{cnt}")
