"""One-off (not a tool): both scripted crawls on a boxier swing than Algorithm 1's parabola.

    python docs/results/lowlr_2026-12-16/swing_shape.py P baseline,edge-aware

The swing's lift becomes h (1 - |2s - 1|^P) (P = 2: the parabola 4 h s (1 - s), the gait as it is; a larger
P lifts and lowers the foot more steeply, so that it lands nearer its commanded x on a tread of any height).
Gait: pitch 0.7 / 0.35 rad, stand_drop 0.3; 10 episodes per cell, seeds 0-9, CPU twin. Output:
swing_shape_crawls.txt.
"""
import sys

from jaxstep import gait
from jaxstep.kinematics import xp_of

P = float(sys.argv[1])


def swing_point(start, end, apex, s, extend):
    xp = xp_of(start, end, s)
    sc = xp.clip(s, 0.0, 1.0)
    pos = start + sc[..., None] * (end - start)
    lift = apex * (1.0 - xp.abs(2.0 * sc - 1.0) ** P)
    zero = 0.0 * (sc + lift)
    return pos + xp.stack([zero, zero, lift - extend + zero], axis=-1)


if P != 2:
    gait.swing_point = swing_point

from eval import baseline, episode  # noqa: E402  (after the patch, as the twin looks it up at call time)
from models import stairs  # noqa: E402

step = gait.StableStepConfig(pitch_gain=0.7, max_pitch=0.35, stand_drop=0.3)
cells = [(1, h, 0.3) for h in (0.05, 0.08, 0.11, 0.13, 0.15)] + [(3, 0.12, 0.3), (3, 0.15, 0.3), (4, 0.10, 0.25)]
for name in sys.argv[2].split(","):
    row = []
    for n, h, t in cells:
        sc = stairs.StairsConfig(n_steps=n, tread=t)
        pol = (baseline.BaselinePolicy(step_cfg=step) if name == "baseline"
               else baseline.EdgeAwareCrawl(stairs_cfg=sc, step_cfg=step))
        cfg = episode.EpisodeConfig(height=h, stairs=sc, step=step)
        rs = episode.run_episodes(pol, episode.Scene(sc), cfg, list(range(10)))
        row.append(f"{n}x{int(h * 100)}:{sum(r['success'] for r in rs) * 10}")
    print("p", P, name, " ".join(row), flush=True)
