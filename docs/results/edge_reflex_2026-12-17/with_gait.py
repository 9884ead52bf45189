"""A copy of a policy file whose header runs it on another stable-step gait (e.g. the edge reflex, zero-shot):
    python docs/results/edge_reflex_2026-12-17/with_gait.py models/sac_policy.npz runs/reflex/shipped_edge09.npz edge_nz=0.9
The eval tools read a policy's gait from its header (eval.policy.step_config), so eval.select / eval.table4 on
the copy evaluate the same actor on that gait. NumPy only."""

import json
import sys

import numpy as np

from eval.policy import GAIT_FIELDS


def main(src: str, dst: str, *settings: str) -> None:
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(str(arrays["header"]))
    for s in settings:
        name, value = s.split("=")
        if name not in GAIT_FIELDS:
            raise SystemExit(f"error: {name} is not one of {GAIT_FIELDS}")
        header.setdefault("gait", {})[name] = float(value)
    arrays["header"] = np.array(json.dumps(header))
    np.savez(dst, **arrays)
    print(dst, header["gait"])


if __name__ == "__main__":
    main(*sys.argv[1:])
