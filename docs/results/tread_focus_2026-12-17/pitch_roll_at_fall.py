"""Trunk tilt, pitch and roll, the feet's rise and run, foot heights and x at 60 / 40 / 20 / 10 / 1 ticks before the end
of one episode each: python pitch_roll_at_fall.py POLICY STEPS:HEIGHT:TREAD:SEED ..."""
import sys, numpy as np
from eval import episode, cpu_step
from eval.run import load_policy
from models import stairs
from jaxstep import gait
policy = load_policy(sys.argv[1])
for spec in sys.argv[2:]:
    n, h, t, seed = spec.split(":"); n, h, t, seed = int(n), float(h), float(t), int(seed)
    layout = stairs.StairsConfig(n_steps=n, tread=t)
    cfg = episode.on_own_gait(policy, episode.EpisodeConfig(height=h, stairs=layout))
    scene = episode.Scene(layout)
    hist = []
    def on_tick(i, d):
        r = cpu_step.Reader(scene.ids, 1); r.read([d], np.array([0])); m = r.measurement(np.array([0]))
        w, x, y, z = m.trunk_quat[0]
        roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)); pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
        rise, run = gait.front_over_rear(m.feet)
        hist.append((float(gait.tilt_of(m.trunk_quat)[0]), float(pitch), float(roll), float(rise[0]), float(run[0]),
                     tuple(np.round(m.feet[0, :, 2], 3)), tuple(np.round(m.feet[0, :, 0], 3))))
    rec = episode.run_episodes(policy, scene, cfg, [seed], batch=1, on_tick=on_tick)[0]
    print(spec, rec["success"], rec["fell"])
    for k in [-60, -40, -20, -10, -1]:
        tl, p, r, rise, run, fz, fx = hist[k]
        print(f"  t{k}: tilt {tl:.3f} pitch {p:.3f} roll {r:.3f} rise {rise:.3f} run {run:.3f} feet z {fz} x {fx}")
