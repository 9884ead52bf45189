"""At each tilt fall: the trunk tilt and the pitch the gait commands from the feet (feet_pitch).
python tilt_at_fall.py POLICY EPS CELL..."""
import sys, numpy as np
from eval import episode, cpu_step
from eval.run import load_policy
from models import stairs
from jaxstep import gait
P, n_eps = sys.argv[1], int(sys.argv[2])
policy = load_policy(P)
for cell in sys.argv[3:]:
    n, h, t = cell.split(":"); n, h, t = int(n), float(h), float(t)
    layout = stairs.StairsConfig(n_steps=n, tread=t)
    cfg = episode.on_own_gait(policy, episode.EpisodeConfig(height=h, stairs=layout))
    scene = episode.Scene(layout)
    for seed in range(n_eps):
        last = {}
        def on_tick(i, d):
            r = cpu_step.Reader(scene.ids, 1); r.read([d], np.array([0])); m = r.measurement(np.array([0]))
            last.update(tilt=float(gait.tilt_of(m.trunk_quat)[0]), cmd=float(gait.feet_pitch(m.feet, cfg.step)[0]),
                        tc=bool(m.trunk_contact[0]), x=float(m.com[0, 0]))
            last.setdefault("max_tilt", 0.0); last["max_tilt"] = max(last["max_tilt"], last["tilt"])
        rec = episode.run_episodes(policy, scene, cfg, [seed], batch=1, on_tick=on_tick)[0]
        if not rec["success"]:
            print(cell, seed, "fell" if rec["fell"] else "timeout", {k: round(v, 3) for k, v in last.items()}, flush=True)
