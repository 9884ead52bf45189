"""One-off (not a tool): the weight average of exported policy files of one run.

    python docs/results/lowlr_2026-12-16/average_policies.py OUT.npz P1.npz P2.npz ...

Each file's observation normaliser is folded into its first layer (w0 / std, b0 - (mean / std) @ w0),
exactly, then every array is averaged; OUT has mean 0 and std 1 and the last file's header (plus
`averaged_from`). Used for the stochastic-weight-average check of the tenth session (docs/RESULTS.md).
"""
import json
import sys

import numpy as np

out, paths = sys.argv[1], sys.argv[2:]
files = [dict(np.load(p, allow_pickle=False)) for p in paths]
n_layers = sum(1 for k in files[0] if k.startswith("w"))
acc = {}
for z in files:
    mean, std = z["obs_mean"].astype(np.float64), z["obs_std"].astype(np.float64)
    arrays = {"w0": z["w0"] / std[:, None], "b0": z["b0"] - (mean / std) @ z["w0"]}
    for i in range(1, n_layers):
        arrays[f"w{i}"], arrays[f"b{i}"] = z[f"w{i}"].astype(np.float64), z[f"b{i}"].astype(np.float64)
    for k, v in arrays.items():
        acc[k] = acc.get(k, 0.0) + v / len(files)
header = json.loads(str(files[-1]["header"]))
header["averaged_from"] = paths
result = {k: v.astype(np.float32) for k, v in acc.items()}
result["obs_mean"] = np.zeros_like(files[0]["obs_mean"])
result["obs_std"] = np.ones_like(files[0]["obs_std"])
result["header"] = np.array(json.dumps(header))
np.savez(out, **result)
