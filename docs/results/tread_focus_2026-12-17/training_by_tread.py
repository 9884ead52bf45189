"""Training success by tread x height over flights of 3-4 steps: python training_by_tread.py EPISODES.json FROM_STEP [TO_STEP]"""
import json, sys, numpy as np
E = json.load(open(sys.argv[1])); lo = int(sys.argv[2]); hi = int(sys.argv[3]) if len(sys.argv) > 3 else 10**12
E = [e for e in E if lo <= e['env_step'] < hi]
print(len(E), "episodes; all", round(np.mean([e['success'] for e in E]), 3),
      "singles", round(np.mean([e['success'] for e in E if e['stairs'] == 1]), 3))
for tb in [(0.25, 0.283), (0.283, 0.317), (0.317, 0.351)]:
    row = []
    for hb in [(0.05, 0.08), (0.08, 0.12), (0.12, 0.151)]:
        s = [e['success'] for e in E if e['stairs'] >= 3 and tb[0] <= e['tread'] < tb[1] and hb[0] <= e['height'] < hb[1]]
        row.append(f"{len(s):4d} {np.mean(s) if s else float('nan'):.2f}")
    print(tb, " | ".join(row))
