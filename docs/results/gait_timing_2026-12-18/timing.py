"""Successes of one policy file on flight cells with its stable step's timing changed, zero-shot (CPU twin,
seeds 0 .. EPISODES-1):
    python docs/results/gait_timing_2026-12-18/timing.py EPISODES STEPS:HEIGHT:TREAD,... POLICY [FIELD=VALUE ...]
FIELD is any field of jaxstep.gait.StableStepConfig (n_shift, n_settle, n_hold, n_swing, force_threshold, ...);
the policy's recorded gait (pitch, trunk height) is kept and the named fields replace the defaults."""
import dataclasses
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "stance_search_2026-12-17"))
from cells import course, episode, load_policy  # noqa: E402  (the cell set-up of that folder's scripts)


def main(n_eps: int, cells: list[str], path: str, settings: list[str]) -> None:
    pol = load_policy(path)
    fields = {f.name: f.type for f in dataclasses.fields(pol.step_cfg)}
    over = {}
    for s in settings:
        name, value = s.split("=")
        if name not in fields:
            raise SystemExit(f"error: {name} is not a StableStepConfig field")
        over[name] = int(value) if fields[name] in (int, "int") else float(value)
    pol.step_cfg = dataclasses.replace(pol.step_cfg, **over)
    total = 0
    for cell in cells:
        cfg, scene = course(pol, cell)
        recs = episode.run_episodes(pol, scene, cfg, list(range(n_eps)), batch=10)
        ok = sum(r["success"] for r in recs)
        total += ok
        print(cell, ok, flush=True)
    print("total", total, "of", n_eps * len(cells), over, flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2].split(","), sys.argv[3], sys.argv[4:])
