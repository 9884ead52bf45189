"""A copy of a policy file whose header has its body-frame goal read within another horizon (zero-shot):
    python docs/results/goal_horizon_2026-12-18/with_horizon.py models/sac_policy.npz /tmp/shipped_h1.5.npz 1.5
The actor is unchanged; `eval.policy.Policy.features` clips goal - CoM to +-H (`jaxstep.task.policy_input`)
with the header's `policy_input.goal_horizon`, so every eval tool runs the copy with the goal read within H m.
NumPy only."""

import json
import sys

import numpy as np


def main(src: str, dst: str, horizon: str) -> None:
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(str(arrays["header"]))
    header["policy_input"]["goal_horizon"] = float(horizon)
    arrays["header"] = np.array(json.dumps(header))
    np.savez(dst, **arrays)
    print(dst, header["policy_input"])


if __name__ == "__main__":
    main(*sys.argv[1:])
