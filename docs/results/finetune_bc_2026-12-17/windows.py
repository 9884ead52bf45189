"""Training success of runs' episodes by windows of env steps: python windows.py WINDOW RUN... (reads RUN/episodes.json)"""
import json, sys
w = int(sys.argv[1])
for run in sys.argv[2:]:
    eps = json.load(open(f"{run}/episodes.json"))
    print(run)
    last = max(e["env_step"] for e in eps) if eps else 0
    for lo in range(0, last + 1, w):
        sel = [e for e in eps if lo <= e["env_step"] < lo + w]
        if sel:
            s = sum(e["success"] for e in sel)
            print(f"  {lo//1000:4d}-{(lo+w)//1000:4d}k env steps: {s:4d} / {len(sel):4d} = {s/len(sel):.2f}")
